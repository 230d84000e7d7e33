"""Hard case: shading in float32 against float64 (render.precision)."""

import numpy as np
import pytest

SHADING = ("flat", "gouraud", "phong", "exact")
TRANSMISSION = ("blend", "snell", "fresnel")


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", SHADING)
def test_float32_vs_float64_shading(hc, shading, transmission):
    """float32 shading rounds each of ~20 operations by 2^-24 relative; the specular power x^128
    amplifies a relative error by 128. Bound: |ΔI| <= 20·2^-24 + 128·4·2^-24 + ... ≈ 3.2e-5, stated
    as 1e-4 (values <= 1). Geometry (hits, shadow rays, transmission) is float64 in both, so a
    larger difference is a precision bug (a float16 step, a lost term), not rounding."""
    ball = hc.ball(shading, subdivisions=3)
    ball["material"].update(shininess=128.0, transparency=0.7, ior=1.5)
    lights = [{"position": [0.5, 1.0, 1.0, 0.0]},
              {"position": [-1.0, 1.5, 1.5, 1.0], "quadratic_attenuation": 0.3, "spot_direction": [0.5, -1, -1],
               "spot_cutoff_deg": 40.0, "spot_exponent": 10.0}]
    images = {}
    for precision in ("float32", "float64"):
        doc = hc.scene([ball, hc.floor(shading)], lights, precision=precision, transmission=transmission,
                       max_depth=3)
        images[precision] = hc.check(hc.run(doc))
    diff = np.abs(images["float32"] - images["float64"])
    assert diff.max() <= 1e-4, diff.max()
