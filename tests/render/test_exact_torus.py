"""``shading = "exact"`` on meshes of a torus and a cylinder: the moved hits lie on the implicit
surface, their normals are its gradient, and the shadow rays leaving them never meet the mesh
they were moved off (the torus's saddle-shaped inside, where the mesh rises above the surface,
gave dark speckles: the moved point lay under a facet).

The expectations are independent of the code: the torus's implicit equation
``(√(x² + z²) − R)² + y² = r²`` and its gradient, the sag of a chord, and a fact of geometry: a
light on the torus's axis casts no shadow of the torus on itself (the segment from a lit point
to the light lies in the point's meridian plane, where the tube's section is a disc the segment
leaves for good, and the other disc lies past the axis), nor does any light on a convex body.
"""

import numpy as np
import pytest
from scene_builders import camera, scene, scene_doc

from raylab.render import fused, render, shadows, surfaces
from raylab.scene.geometry import make_cylinder, make_sphere, make_torus


def _implicit(p, R, r):
    """``F(p) = (√(x² + z²) − R)² + y² − r²`` and its unit gradient, written from the equation."""
    rho = np.hypot(p[:, 0], p[:, 2])
    F = (rho - R) ** 2 + p[:, 1] ** 2 - r * r
    grad = np.stack([2 * (rho - R) * p[:, 0] / rho, 2 * p[:, 1], 2 * (rho - R) * p[:, 2] / rho], axis=1)
    return F, grad / np.linalg.norm(grad, axis=1, keepdims=True)


def _dense_max(shape, steps=64):
    """The largest signed distance over each face's barycentric grid of step 1/steps."""
    a, b = np.meshgrid(np.arange(steps + 1), np.arange(steps + 1), indexing="ij")
    keep = a + b <= steps
    w = np.stack([a[keep], b[keep], steps - a[keep] - b[keep]], axis=1) / steps
    corners = shape.vertices[shape.faces]
    return max(float(shape.analytic.signed_distance(np.einsum("sk,fkc->fsc", w, c)).max())
               for c in np.array_split(corners, max(1, corners.shape[0] // 256)))


@pytest.mark.parametrize("R, r, m, n", [(1.0, 0.4, 24, 12), (1.0, 0.25, 48, 24), (0.45, 0.15, 48, 24),
                                        (1.0, 0.4, 7, 6), (1.0, 0.4, 24, 11), (1.0, 0.4, 5, 7)])
def test_the_torus_mesh_rises_by_its_inner_chords_sag(R, r, m, n):
    """The mesh rises above the torus by the sag of the innermost ring's chords,
    ``(R − r)(1 − cos(π/m))``, exactly where a ring lies on the inner equator (n even), and by
    no more elsewhere; a grid 16 times finer finds the same maximum."""
    shape = make_torus(R, r, m, n)
    rise = shape.analytic.mesh_rise(shape.vertices, shape.faces)
    sag = (R - r) * (1 - np.cos(np.pi / m))
    if n % 2 == 0:
        assert rise == pytest.approx(sag, rel=1e-12)
    else:
        assert 0 < rise < sag
    assert rise == pytest.approx(_dense_max(shape), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("shape", [make_cylinder(0.5, 1.0, 7), make_cylinder(0.3, 2.0, 48), make_sphere(1.0, 1)],
                         ids=["cylinder7", "cylinder48", "sphere"])
def test_convex_meshes_never_rise_above_their_surface(shape):
    """An inscribed mesh of a convex surface lies inside it: the dense grid's largest signed
    distance is within rounding of 0, and ``mesh_rise`` says 0."""
    assert _dense_max(shape, 16) <= 1e-12
    assert shape.analytic.mesh_rise(shape.vertices, shape.faces) == 0.0


def _torus_doc(*, sections=(24, 12), light=(0.0, 4.0, 0.0), scale=None, translate=(0.0, 0.0, 0.0), size=96,
               shadows_on=True, eye=(0.0, 2.4, 2.6)):
    ring = {"name": "ring", "shape": {"type": "torus", "major_radius": 1.0, "minor_radius": 0.4,
                                      "major_sections": sections[0], "minor_sections": sections[1]},
            "material": {"diffuse": [0.8, 0.6, 0.4], "specular": [0.4, 0.4, 0.4], "shininess": 20.0},
            "shading": "exact", "translate": list(translate)}
    if scale is not None:
        ring["scale"] = scale
    return scene_doc([ring], [{"position": [*light, 1.0]}],
                     camera=camera(eye, translate, width=size, height=size),
                     render={"shadows": shadows_on, "backend": "packets"})


def test_exact_torus_points_lie_on_the_torus_with_its_gradient_normal(monkeypatch):
    """Every moved hit of a translated, scaled torus satisfies the implicit equation to 1e-8
    (object units) and is shaded and shadowed with the equation's unit gradient, to 1e-12; the
    only hits kept on the mesh are those whose ray meets no torus near them (scanned along the
    ray), the inner silhouette where the mesh rises above the surface."""
    monkeypatch.setattr(fused, "covers", lambda frame: False)  # the path whose shadow calls are spied
    moved, sources = [], []
    real_points, real_visibility = surfaces.exact_surface_points, shadows.shadow_visibility

    def points(analytic, p, d, **kw):
        out = real_points(analytic, p, d, **kw)
        moved.append((p.copy(), d.copy(), out.copy()))
        return out

    def visibility(frame, p, ng, error, light, index):
        sources.append((p[index].copy(), ng[index].copy()))
        return real_visibility(frame, p, ng, error, light, index)

    monkeypatch.setattr(surfaces, "exact_surface_points", points)
    monkeypatch.setattr(shadows, "shadow_visibility", visibility)
    T, s = np.array([0.3, -0.2, 0.1]), 1.5
    render(scene(_torus_doc(light=(2.0, 3.0, 2.5), scale=s, translate=T, eye=(0.3, 3.5, 4.2), size=128)))
    p0, d, p = (np.concatenate([x[k] for x in moved]) for k in range(3))
    F, _ = _implicit(p, 1.0, 0.4)
    kept = np.all(p == p0, axis=1)
    assert p.shape[0] > 5000 and kept.sum() < 0.005 * p.shape[0]
    assert np.abs(F[~kept]).max() <= 1e-8
    ts = np.linspace(-0.5, 0.5, 4001)
    for q, dq in zip(p0[kept], d[kept] / np.linalg.norm(d[kept], axis=1, keepdims=True)):
        Fs, _ = _implicit(q + ts[:, None] * dq, 1.0, 0.4)
        assert np.all(Fs > 0), "a kept mesh point whose ray meets the torus"
    world, normals = (np.concatenate([x[k] for x in sources]) for k in range(2))
    F, gradient = _implicit((world - T) / s, 1.0, 0.4)
    on = np.abs(F) <= 1e-8
    assert on.sum() > 0.99 * world.shape[0]
    np.testing.assert_allclose(normals[on], gradient[on], atol=1e-12)


@pytest.mark.parametrize("sections, scale, path", [
    ((24, 12), None, "fused"), ((24, 12), None, "unfused"), ((48, 24), None, "fused"),
    ((24, 11), None, "fused"), ((24, 12), [1.0, 1.6, 0.7], "unfused")])
def test_a_light_on_its_axis_casts_no_shadow_of_the_torus_on_itself(sections, scale, path, monkeypatch):
    """A point light on the torus's axis (also after a non-uniform scale: an affine map keeps
    segments and the axis): every shadow ray of a lit hit reaches the light, so the image is the
    one without shadows, pixel for pixel. Before the push past the mesh's rise, 3.8-4.7% of the
    shadow rays met the mesh over their moved hit (e.g. 228 of 5574)."""
    if path == "unfused":
        monkeypatch.setattr(fused, "covers", lambda frame: False)
    lit = render(scene(_torus_doc(sections=sections, scale=scale)))
    unshadowed = render(scene(_torus_doc(sections=sections, scale=scale, shadows_on=False)))
    (light,) = lit.stats["lights"]
    assert light["shadow_rays_needed"] > 2000
    assert light["lit_hits"] == light["shadow_rays_needed"]
    np.testing.assert_array_equal(lit.image, unshadowed.image)


@pytest.mark.parametrize("light", [(2.0, 3.0, 2.5), (3.0, 0.1, 0.5), (-0.4, -3.0, 1.0)])
def test_an_exact_cylinder_never_shadows_itself(light):
    """A lone cylinder is convex: under any point light every lit hit's shadow ray reaches it.
    (Before grazing rays' roots were bracketed, 18 of 2318 under the first light did not: hits
    whose Newton diverged kept their mesh point, with the true surface's normal.)"""
    doc = scene_doc([{"name": "can", "shape": {"type": "cylinder", "radius": 0.5, "height": 1.2, "sections": 9},
                      "shading": "exact"}], [{"position": [*light, 1.0]}],
                    camera=camera((1.5, 1.2, 2.5), width=96, height=96), render={"backend": "packets"})
    (stats,) = render(scene(doc)).stats["lights"]
    assert stats["shadow_rays_needed"] > 1000
    assert stats["lit_hits"] == stats["shadow_rays_needed"]
