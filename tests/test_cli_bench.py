"""``raylab bench``: runs benchmarks/bench_frames.py's main with the flags given; outside a source
tree it says so in one line and exits 2."""

from pathlib import Path

import pytest

from raylab import cli

ROOT = Path(__file__).resolve().parents[1]


def test_the_command_finds_the_suite_of_this_source_tree():
    assert cli._bench_script() == ROOT / "benchmarks" / "bench_frames.py"
    assert cli._bench_script().is_file()


@pytest.mark.parametrize("flags, want", [([], []), (["--quick"], ["--quick"]),
                                         (["--write-baseline"], ["--write-baseline"])])
def test_flags_reach_the_benchmark_main(tmp_path, monkeypatch, flags, want):
    record = tmp_path / "argv.txt"
    script = tmp_path / "bench_frames.py"
    script.write_text("import pathlib\n"
                      f"def main(argv):\n    pathlib.Path({str(record)!r}).write_text(repr(argv))\n    return 0\n")
    monkeypatch.setattr(cli, "_bench_script", lambda: script)
    assert cli.main(["bench", *flags]) == 0
    assert eval(record.read_text()) == want


def test_quick_and_write_baseline_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["bench", "--quick", "--write-baseline"])
    assert exc.value.code == 2


def test_outside_a_source_tree_one_line_and_status_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "_bench_script", lambda: tmp_path / "nowhere" / "bench_frames.py")
    assert cli.main(["bench"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not found" in err[0] and "pip install -e ." in err[0]
