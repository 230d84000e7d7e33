"""The model registry: one record per model, one family per kind of model, read by everyone.

A model is stated once, in its own module, as a vectorised numpy function (the documented
statement, what :func:`raylab.shading.opengl.light_terms` evaluates) and as small scalar
functions compiled with numba (what the renderer's kernels run), side by side; the module ends
with a record (:class:`SpecularModel`, :class:`AttenuationModel`, :class:`SpotModel`) naming
both, the config name, the formula of the docs table and the parameter rules. A
:class:`Family` collects the records of one kind. Everything that used to keep its own list of
names reads the family instead:

- the config (:mod:`raylab.config`) takes its valid names from :attr:`Family.names`;
- the numpy dispatchers (``models.specular(..., method=...)``) and ``SPECULAR_METHODS`` are
  :attr:`Family.methods`;
- the kernels (:mod:`raylab.shading.kernels`) take each model's integer code from
  :meth:`Family.code` and call the model's scalar functions through :meth:`Family.dispatcher`;
- the docs table (the README's "The models") has the row :meth:`Family.docs_row` of each
  model, checked by ``tests/shading/test_model_registry.py``.

Dispatch
--------
A kernel holds a model's integer code (a runtime value, one per group of points).
:meth:`Family.dispatcher` generates, from the family's records, the source of one small numba
function ``dispatch(code, *args)`` made of ``if code == k: return model_k(*args)`` branches
and compiles it. numba inlines the branches into the kernel's loop, where the code is loop
invariant, so LLVM hoists the test out of the loop: the kernel runs as if written for that
model. (Iterating a tuple of functions with ``literal_unroll`` would type them as first-class
function values: an experimental numba feature that warns, and calls through pointers.)

Cached kernels and their dependencies
-------------------------------------
numba's on-disk cache (``cache=True``) keys a compiled function on its own file's time stamp,
its bytecode and its closure variables, *not* on the functions it calls: a kernel cached in
``kernels.py`` would keep running a model's old code after that model's file changed. So the
kernels that are called from Python are built by a factory with :data:`FINGERPRINT` (a hash of
the source of every model module, of :mod:`raylab.numerics` and of :mod:`raylab.fastpow`) as a closure variable: editing
any model changes the key and recompiles them once; otherwise a fresh process loads them from
the cache as before. The dispatchers and scalar helpers are not cached themselves (they are only
ever compiled inside a kernel).
"""

from __future__ import annotations

import hashlib
import inspect
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from raylab.jit import njit
from raylab import fastpow, numerics
from raylab.numerics import JIT_PART, pow_clamped, pow_clamped_scalar

__all__ = [
    "SCALAR_JIT",
    "AttenuationModel",
    "DiffuseModel",
    "Family",
    "Model",
    "Parameter",
    "ParameterError",
    "SpecularModel",
    "SpotModel",
    "fingerprint",
    "normalized_power",
    "normalized_power_scalar",
    "power",
    "power_scalar",
    "specular_lobe",
]


#: numba options of every model's scalar functions and of the dispatchers: inlined by numba
#: itself (``inline="always"``), not left to LLVM's inliner, whose size threshold refused the
#: larger lobes (a normalised half vector with its limits): the call stayed in the kernel's
#: geometry loop, which then was not vectorised (twice the kernel's time).
SCALAR_JIT = dict(JIT_PART, inline="always")


@dataclass(frozen=True)
class Model:
    """What every model record holds.

    Attributes
    ----------
    name : str
        The config name (``light_model.specular = "phong"``) and ``method=`` of the numpy
        dispatchers.
    numpy : callable
        The numpy statement (public function of :mod:`raylab.shading.models`).
    formula : str
        The formula column of the docs table, verbatim.
    label : str
        The model column of the docs table.
    physical : bool
        A physically based model (the microfacet term, the Lambert BRDF): its object reads the
        lights in radiometric units (docs/models.md, "Units") and ``raylab render --explain``
        names it.
    """

    name: str
    numpy: Callable
    formula: str
    label: str
    physical: bool = False  # a physically based term (radiometric units): the planner lists its objects

    @property
    def function(self) -> str:
        """The function column of the docs table: ``models.<numpy function name>``."""
        return f"models.{self.numpy.__name__}"


@dataclass(frozen=True)
class SpecularModel(Model):
    """A specular lobe ``f_spec(ns, wi, wo, shininess)``, 0 wherever ``ns·wi <= 0`` (GL's ``f_i``).

    The compiled execution is split in two, as the kernel's passes are: ``cosine`` (no ``pow``,
    so the kernel's geometry loop stays vectorisable) and ``value`` (the power, only where it
    is used).

    Attributes
    ----------
    cosine : numba function ``(n0, n1, n2, wx, wy, wz, v0, v1, v2, cos_theta_i, roughness, ior,
        extinction, zero, one) -> (defined, c)``
        The lobe's cosine ``c`` at one point (``n`` and ``wo = v`` limited, ``wi`` finite,
        ``cos_theta_i = n·wi > 0``) and whether the lobe is defined there; a model without a
        power (GGX) returns its whole lobe here. ``roughness, ior, extinction`` are the
        material's (``GLMaterial``), read by the microfacet model only.
    value : numba function ``(c, cos_theta_i, shininess, factor, zero, one) -> f_spec``
        :func:`power_scalar` or :func:`normalized_power_scalar`.
    factor : callable or None
        ``factor(shininess)`` in the working dtype, the normalisation the kernel computes once
        per material with the numpy statement's own function; None: no factor (1).
    parameters : tuple of str
        The material parameters the model reads beyond ``shininess`` (keyword arguments of its
        numpy statement, fields of ``GLMaterial``); () for the Phong family.
    """

    cosine: Callable = None
    value: Callable = None
    factor: Callable | None = None
    parameters: tuple = ()


@dataclass(frozen=True)
class DiffuseModel(Model):
    """A diffuse term ``factor · max(ns·wi, 0)``.

    Attributes
    ----------
    factor : callable ``(dtype) -> scalar``
        The constant factor in the working dtype, which the kernels' terms pass multiplies
        ``max(N·L, 0)`` by (the numpy statement multiplies by the same value).
    """

    factor: Callable = None


@dataclass(frozen=True)
class AttenuationModel(Model):
    """A distance attenuation ``att(d, kc, kl, kq)`` of a positional light.

    Attributes
    ----------
    scalar : numba function ``(d, kc, kl, kq, zero, one) -> att`` for ``d = |d| >= 0``.
    coefficients : bool
        Whether the model reads ``kc, kl, kq``; the numpy statement of a model that does not
        takes ``d`` alone.
    """

    scalar: Callable = None
    coefficients: bool = True


@dataclass(frozen=True)
class SpotModel(Model):
    """A spot factor of the cosine ``cos γ = wl·axis`` between the spot's axis and the point.

    Attributes
    ----------
    scalar : numba function ``(cos_gamma, exponent, cos_cutoff, not_a_spot, zero, one) -> spot``
        ``not_a_spot``: the light's cutoff is exactly 180° (GL's "not a spot").
    factor : callable ``(cos_gamma, exponent, cos_cutoff, not_a_spot) -> spot``
        The numpy statement on cosines (arrays of one dtype), which :attr:`numpy` wraps; a light
        hands it the constants it computed once (``GLLight.constants``).
    """

    scalar: Callable = None
    factor: Callable = None


class ParameterError(ValueError):
    """A value a family's :class:`Parameter` refuses (:meth:`Family.check`).

    Carries ``name`` (the parameter, which is also its scene key), ``value`` (as checked, a
    float) and ``rule`` (its words, :meth:`Parameter.describe`): the records (``GLLight``,
    ``GLMaterial``, ``Material``) are the one place a parameter is checked, and the config words
    their refusal with the file and the key path (``raylab.config``).
    """

    def __init__(self, name: str, value: float, rule: str):
        super().__init__(f"{name} must {rule}, got {value!r}")
        self.name, self.value, self.rule = name, value, rule


@dataclass(frozen=True)
class Parameter:
    """A parameter every model of a family reads, with the values it may take.

    Attributes
    ----------
    name : str
        The ``GLLight`` / ``GLMaterial`` field (and scene key).
    lo, hi : float
        The closed range of accepted values (finite values only).
    also : tuple of float
        Values accepted outside the range (GL's cutoff 180, "not a spot"; an infinite
        extinction, the perfect conductor).
    gl : str
        GL's name of the parameter.
    """

    name: str
    lo: float
    hi: float = math.inf
    also: tuple = ()
    gl: str = ""

    def accepts(self, value: float) -> bool:
        """Whether ``value`` is allowed (NaN never is; ±inf only when listed in ``also``)."""
        return (math.isfinite(value) and self.lo <= value <= self.hi) or value in self.also

    def describe(self) -> str:
        """The rule in words, for error messages: ``"lie in [0.0, 90.0] or be 180.0"``, or
        ``"be >= 0.0"`` for a parameter bounded below only."""
        rule = f"be >= {self.lo}" if self.hi == math.inf else f"lie in [{self.lo}, {self.hi}]"
        return rule + "".join(f" or be {v}" for v in self.also)


class Family:
    """The models of one kind, in code order (the first is the kernels' specialised default).

    Parameters
    ----------
    kind : str
        ``"specular"``, ``"attenuation"`` or ``"spot"``: the word of the error messages.
    models : sequence of Model
    parameters : sequence of Parameter
        The light's or material's parameters the family's models read, and their rules
        (:class:`~raylab.shading.opengl.GLLight` and ``GLMaterial`` check them).
    """

    def __init__(self, kind: str, models, parameters=()):
        self.kind = kind
        self.models = tuple(models)
        self.parameters = {p.name: p for p in parameters}
        names = [m.name for m in self.models]
        if len(set(names)) != len(names):
            raise ValueError(f"{kind} models registered twice: {names}")
        self._by_name = {m.name: m for m in self.models}

    @property
    def names(self) -> tuple[str, ...]:
        """The config names, in code order."""
        return tuple(self._by_name)

    @property
    def methods(self) -> dict[str, Callable]:
        """``{name: numpy statement}``, the ``*_METHODS`` tables of :mod:`raylab.shading.models`."""
        return {m.name: m.numpy for m in self.models}

    def get(self, name: str) -> Model:
        """The record named ``name``; ValueError naming the known ones otherwise."""
        try:
            return self._by_name[name]
        except (KeyError, TypeError):
            raise ValueError(
                f"unknown {self.kind} method {name!r}; expected one of {', '.join(map(repr, self.names))}"
            ) from None

    def check(self, name: str, value) -> float:
        """``value`` as a float if the parameter ``name`` accepts it, else :class:`ParameterError`."""
        v = float(value)
        if not self.parameters[name].accepts(v):
            raise ParameterError(name, v, self.parameters[name].describe())
        return v

    def code(self, name: str) -> int:
        """The kernels' integer code of the model named ``name`` (its position)."""
        return self.models.index(self.get(name))

    def dispatcher(self, attribute: str, arguments: str):
        """A numba function ``dispatch(code, <arguments>)`` returning ``models[code].<attribute>(
        <arguments>)``, generated from the records (see the module); ``arguments`` is the
        comma-separated parameter list of the scalar functions. Models sharing a function share
        its branch (fewer branches keep the kernels' loops within what LLVM unswitches and
        vectorises)."""
        functions = []  # each distinct function once, with the codes that use it
        for code, model in enumerate(self.models):
            f = getattr(model, attribute)
            for entry in functions:
                if entry[0] is f:
                    entry[1].append(code)
                    break
            else:
                functions.append((f, [code]))
        lines = [f"def dispatch_{self.kind}_{attribute}(code, {arguments}):"]
        for k, (_, codes) in enumerate(functions[:-1]):
            test = " or ".join(f"code == {c}" for c in codes)
            lines += [f"    if {test}:", f"        return model_{k}({arguments})"]
        lines.append(f"    return model_{len(functions) - 1}({arguments})")  # codes are checked by the caller
        source = "\n".join(lines) + "\n"
        namespace = {f"model_{k}": f for k, (f, _) in enumerate(functions)}
        exec(compile(source, f"<raylab.shading.registry: {self.kind}.{attribute} dispatch>", "exec"), namespace)
        dispatch = namespace[f"dispatch_{self.kind}_{attribute}"]
        dispatch.source = source
        return njit(**SCALAR_JIT)(dispatch)

    def docs_row(self, model: Model) -> str:
        """The model's row of the README's table of models (``| model | name | formula | function |``)."""
        return f"| {model.label} | `{model.name}` | {model.formula} | `{model.function}` |"

    def sources(self) -> list[Path]:
        """The files defining this family's models (numpy and scalar functions)."""
        files = set()
        for m in self.models:
            for f in vars(m).values():
                f = getattr(f, "py_func", f)
                if callable(f) and getattr(f, "__module__", None) in sys.modules:
                    files.add(Path(inspect.getfile(f)))
        return sorted(files)


def fingerprint(*families: Family) -> int:
    """A 63-bit hash of the source of every module defining a model of ``families``, of
    :mod:`raylab.numerics`, of :mod:`raylab.fastpow` and of this module: the closure variable of
    the cached kernels."""
    files = {Path(numerics.__file__), Path(fastpow.__file__), Path(__file__)}
    for family in families:
        files.update(family.sources())
    h = hashlib.sha256()
    for path in sorted(files):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return int.from_bytes(h.digest()[:8], "little") >> 1


# --------------------------------------------------------------------------- specular values
def power(cos_s, cos_theta_i, shininess, factor):
    """The lobe's value ``min(c, 1)^shininess`` (``cos_theta_i`` and ``factor`` unused)."""
    return pow_clamped(cos_s, shininess)


@njit(**SCALAR_JIT)
def power_scalar(cos_s, cos_theta_i, shininess, factor, zero, one):
    """:func:`power` at one point."""
    return pow_clamped_scalar(cos_s, shininess, zero, one)


def normalized_power(cos_s, cos_theta_i, shininess, factor):
    """A normalised lobe's value ``factor · min(c, 1)^shininess · cos θ_i``.

    The normalisation factors of the Phong family (Lewis 1994; Giesen 2009) are derived for
    the BRDF as it enters the rendering equation, multiplied by the irradiance cosine
    ``cos θ_i = ns·wi``: ``∫ f cos θ_i dω_i = 1`` at normal view. GL's specular term has no
    such cosine, so a normalised model applies it here; with it the lobe integrates to 1 over
    the hemisphere (tested), without it it would not.
    """
    return factor * pow_clamped(cos_s, shininess) * cos_theta_i


@njit(**SCALAR_JIT)
def normalized_power_scalar(cos_s, cos_theta_i, shininess, factor, zero, one):
    """:func:`normalized_power` at one point, in its order: ``(factor · power) · cos θ_i``."""
    return factor * pow_clamped_scalar(cos_s, shininess, zero, one) * cos_theta_i


def specular_lobe(cosine, value, factor, ns, wi, wo, shininess, **parameters):
    """The numpy statement of a specular model from its parts (each model's public function
    calls this with its own ``cosine``, its ``value`` and its ``factor``).

    ``f_spec = value(c, cos θ_i, shininess, factor(shininess))`` where ``cos θ_i = ns·wi > 0``
    and the lobe is defined (``defined, c = cosine(ns, wi, wo, cos θ_i)``), exactly 0
    elsewhere: GL's ``f_i``, so ``0^0`` never lights a back face. The inputs follow the
    house rules (:mod:`raylab.numerics`): dtype rule, infinite vectors as limit directions.
    ``parameters`` (a microfacet model's roughness and index) go to ``cosine`` in the working
    dtype (they are weak: they take it, they do not set it).
    """
    dtype = numerics.float_dtype(ns, wi, wo, shininess)
    ns, wi, wo = (numerics.limit_direction(numerics.as_dtype(v, dtype)) for v in (ns, wi, wo))
    shininess = numerics.as_dtype(shininess, dtype)
    cos_theta_i = numerics.dot_limited(ns, wi)
    extra = {k: numerics.as_dtype(v, dtype) for k, v in parameters.items()}
    defined, c = cosine(ns, wi, wo, cos_theta_i, **extra)
    f = dtype.type(1) if factor is None else factor(shininess)
    with np.errstate(over="ignore", invalid="ignore"):
        lobe = value(c, cos_theta_i, shininess, f)
    return np.where((cos_theta_i > 0) & defined, lobe, dtype.type(0))
