"""The runner on a real tiny experiment: progress lines as variants finish, stages that add up."""

import json
import textwrap

import pytest

from raylab.experiment import run_experiment
from raylab.render import render as real_render

CONFIG = """
[experiment]
name = "tiny-groups"
question = "Does the runner report each variant as it finishes?"
reference = "backdrop=dark,shading=exact"
reference_per = ["backdrop"]
min_repeats = 3
max_repeats = 3
warmup = 1
metrics = ["rmse", "flip"]

[scene]
background = [0.1, 0.1, 0.1]
[scene.camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
width = 16
height = 12
fov_deg = 40
[[scene.lights]]
position = [2, 2, 4]
[[scene.objects]]
name = "ball"
shape = { type = "sphere", subdivisions = 1 }

[grid.backdrop]
dark = { "background" = [0.0, 0.0, 0.0] }
light = { "background" = [0.8, 0.8, 0.8] }

[grid]
"objects[0].shading" = ["exact", "flat"]
"""


def test_non_terminal_progress_prints_one_line_per_variant_as_it_finishes(tmp_path, capsys):
    path = tmp_path / "e.toml"
    path.write_text(textwrap.dedent(CONFIG))
    seen_at_call = []

    def render_fn(scene, *, threads=None):
        seen_at_call.append(capsys.readouterr().err)  # what stderr got since the last call
        return real_render(scene, threads=threads)

    run_experiment(path, results_root=tmp_path / "results", progress=True, threads=1, render_fn=render_fn,
                   report=False)
    seen_at_call.append(capsys.readouterr().err)
    printed = "".join(seen_at_call)
    lines = printed.strip().splitlines()
    assert len(lines) == 4, printed  # capsys' stderr is not a terminal: plain lines, no bar
    assert [line.split(" ", 2)[1] for line in lines] == ["[1/4]", "[2/4]", "[3/4]", "[4/4]"]
    for line in lines:
        assert line.startswith("tiny-groups [") and " ms ±" in line and "renders)" in line
    # the dark group's two lines were printed before the light group's first render
    per_group = 2 * (1 + 3)
    before_light = "".join(seen_at_call[: per_group + 1])
    assert before_light.count("\n") == 2 and "backdrop=dark,shading=flat" in before_light
    assert "backdrop=light" not in before_light


def test_table_stages_plus_other_equal_the_frame_time(tmp_path):
    path = tmp_path / "e.toml"
    path.write_text(textwrap.dedent(CONFIG))
    run_dir = run_experiment(path, results_root=tmp_path / "results", progress=False, threads=2, report=False)
    table = json.loads((run_dir / "table.json").read_text())
    for row in table["rows"]:
        stages = {k: v for k, v in row.items() if k.startswith("seconds.")}
        assert {"seconds.other", "seconds.shading", "seconds.primary"} <= set(stages)
        assert sum(stages.values()) == pytest.approx(row["seconds_median"], rel=0.01)
        assert row["seconds_ci_low"] <= row["seconds_median"] <= row["seconds_ci_high"]
        assert row["seconds_repeats"] == 3 and row["first_call_seconds"] > 0
        stats = json.loads((run_dir / f"{row['stem']}.stats.json").read_text())
        assert stats["timing"]["render_calls"] == 1 + 3
    assert [len(g["variants"]) for g in table["groups"]] == [2, 2]
