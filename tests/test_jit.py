"""raylab.jit: a deferred kernel computes what ``numba.njit`` of the same function computes, and
reaches the kernels it calls however it names them (a global, ``module.name``, a closure cell,
an argument), ``prange`` included; Python's own results are the second method."""

import types

import numba
import numpy as np
import pytest

from raylab import jit


@jit.njit(inline="always", nogil=True)
def _square(x):
    return x * x


@jit.njit(nogil=True)
def _sum_squares(a):
    total = 0.0
    for i in range(a.shape[0]):
        total += _square(a[i])  # a global lazy kernel, inlined
    return total


_probe = types.ModuleType("raylab_jit_probe")  # a module attribute holding a lazy kernel
_probe.cube = jit.njit(lambda x: x * x * x)


@jit.njit(nogil=True)
def _sum_cubes(a):
    total = 0.0
    for i in range(a.shape[0]):
        total += _probe.cube(a[i])
    return total


@jit.njit(parallel=True)
def _parallel_squares(a, out):
    for i in jit.prange(a.shape[0]):
        out[i] = _square(a[i])


@jit.njit
def _apply(f, x):
    return f(x)


def _closure_kernel():
    inner = jit.njit(lambda x: x + 1.0)

    @jit.njit
    def outer(x):
        return inner(x) * 2.0

    return outer


def test_a_lazy_kernel_is_made_on_first_call_with_its_options():
    kernel = jit.njit(nogil=True, error_model="numpy")(lambda x: x / 0.0)
    assert kernel._dispatcher is None  # nothing made until it is called
    assert kernel(1.0) == np.inf  # error_model="numpy": 1 / 0 is inf, as numpy says
    assert isinstance(kernel.dispatcher, numba.core.registry.CPUDispatcher)
    assert kernel.dispatcher.targetoptions["nogil"] is True
    assert kernel.signatures  # numba's attributes through the lazy kernel


def test_globals_module_attributes_closures_and_arguments_are_bound():
    a = np.arange(7, dtype=np.float64) - 3.0
    assert _sum_squares(a) == float(sum(x * x for x in a))
    assert _sum_cubes(a) == float(sum(x * x * x for x in a))
    assert _closure_kernel()(2.5) == 7.0
    assert _apply(_square, 3.0) == 9.0  # a lazy kernel passed as a value types as its dispatcher


def test_prange_runs_in_python_and_in_the_compiled_kernel():
    assert list(jit.prange(2, 5)) == [2, 3, 4]
    a = np.linspace(-1.0, 1.0, 101)
    out = np.empty_like(a)
    _parallel_squares(a, out)
    np.testing.assert_array_equal(out, a * a)
    assert _parallel_squares.targetoptions.get("parallel")


@jit.njit
def _made_by_the_next_test(x):
    return x + 0.5


def test_a_made_kernel_replaces_its_module_global_and_the_lazy_one_still_calls_it():
    lazy = globals()["_made_by_the_next_test"]
    assert isinstance(lazy, jit.LazyKernel)
    assert lazy(1.0) == 1.5
    made = globals()["_made_by_the_next_test"]
    assert isinstance(made, numba.core.registry.CPUDispatcher)  # callers in this module: no detour
    assert lazy.dispatcher is made and lazy(2.0) == made(2.0) == 2.5


@jit.intrinsic
def _float_bits(typingctx, x):
    """The bits of a float64 as an int64."""
    from llvmlite import ir
    from numba.core import types as nbtypes

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return nbtypes.int64(nbtypes.float64), codegen


@jit.njit
def _exponent_field(x):
    return (_float_bits(x) >> 52) & 0x7FF


def test_a_lazy_intrinsic_is_made_for_the_kernel_that_calls_it_and_refuses_python_calls():
    lazy = globals()["_float_bits"]
    assert isinstance(lazy, jit.LazyIntrinsic) and lazy._intrinsic is None
    # IEEE 754 binary64: 1.0 is 0x3FF0000000000000, 2^-1074 has exponent field 0, 2^1000 has 1023 + 1000
    assert _exponent_field(1.0) == 0x3FF and _exponent_field(5e-324) == 0 and _exponent_field(2.0**1000) == 2023
    assert _exponent_field(-0.75) == 0x3FE  # the sign bit is not part of the field
    assert globals()["_float_bits"] is lazy.intrinsic  # bound where the kernel's compilation looked
    with pytest.raises(TypeError, match="only compiled code calls it"):
        lazy(1.0)
