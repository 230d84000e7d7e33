"""numba's ``njit``, deferred: a kernel is handed to numba when it is first called, not when its
module is imported.

Importing numba takes 0.2-0.3 s of a fresh process (benchmarks/README.md, "Cold start"), more
than everything else ``import raylab.config, raylab.render`` needs; a script that only reads a
scene, or renders with ``kernels = "numpy"`` and the embreex backend, never pays it.
:func:`njit` returns a :class:`LazyKernel`; its first call (or the first compiled kernel that
refers to it) imports numba and makes the real dispatcher with the same options, so the kernel,
its cache file and its signatures are exactly what ``numba.njit(**options)`` at import gave.

A compiled kernel reaches other kernels through its globals (``f``, or ``module.f``), its
closure cells and :data:`prange`; numba reads those when it compiles, so making a kernel's
dispatcher first replaces every lazy kernel it refers to by that kernel's dispatcher, there and
then (recursively), and :data:`prange` by ``numba.prange``; the kernel's own module name is
rebound to the dispatcher too. Python callers that imported the name elsewhere keep calling the
:class:`LazyKernel`: one attribute test and call more (about a microsecond).

:func:`intrinsic` defers ``numba.extending.intrinsic`` the same way (a :class:`LazyIntrinsic`,
made into numba's intrinsic when the first kernel that calls it is compiled): the few operations
numba's Python subset cannot state, such as reading a float's bits as an integer
(:mod:`raylab.fastpow`); their typing functions import numba's types only when they run.

A cached kernel (``cache=True``) is loaded from numba's disk cache without numba's typing and
lowering registries (:class:`LoadingCache`): numba refreshes its target context before every
cache load, which imports some 50 of its modules, scipy.linalg among them, and installs their
registries, 0.2 s of a fresh process (benchmarks/README.md, "Cold start, second pass"); a loaded
kernel is object code and needs only what it links against. Compiling still refreshes first
(numba's compiler does it itself), so a cache miss is compiled exactly as before.
"""

from __future__ import annotations

import functools
import sys
import threading
import types
import weakref

__all__ = ["FORWARDED", "LazyIntrinsic", "LazyKernel", "intrinsic", "loaded_kernels", "njit", "numba_module", "prange",
           "when_numba_imported"]

_lock = threading.RLock()  # one thread makes a kernel's dispatcher (and numba's import)
_hooks: list = []
_numba = None
_loading_cache = None  # the LoadingCache class, made with numba's import (None: numba lacks what it needs)
_made = weakref.WeakSet()  # the dispatchers made by LazyKernels


def when_numba_imported(hook) -> None:
    """Call ``hook()`` once numba is imported (now, if it is already): what must see numba's
    first compile or cache load (the stage timer's compiler clock) registers here."""
    with _lock:
        if _numba is not None:
            hook()
        else:
            _hooks.append(hook)


def numba_module():
    """numba, imported on first need, with the lazy kernels known to its typing."""
    global _numba, _loading_cache
    if _numba is not None:
        return _numba
    with _lock:
        if _numba is None:
            import numba
            from numba.extending import typeof_impl

            @typeof_impl.register(LazyKernel)
            def _typeof_lazy(value, context):  # a lazy kernel passed as a value types as its dispatcher
                return typeof_impl(value.dispatcher, context)

            _loading_cache = _make_loading_cache()
            _numba = numba
            for hook in _hooks:
                hook()
            _hooks.clear()
    return _numba


def _make_loading_cache():
    """:class:`LoadingCache` over numba's ``FunctionCache``, or None if this numba's cache does
    not have the two methods it relies on (then kernels keep numba's own cache)."""
    from numba.core.caching import FunctionCache
    from numba.core.runtime import nrt

    if not all(hasattr(FunctionCache, name) for name in ("_guard_against_spurious_io_errors", "_load_overload")):
        return None

    class LoadingCache(FunctionCache):
        """numba's cache of a kernel's compiled signatures, loaded without refreshing the target
        context first (numba's ``Cache.load_overload`` does, to have it ready for a compile that a
        load does not do). What a loaded library links against is set up instead: numba's runtime
        (NRT: its compiled atomic helpers and C entry points, ``rtsys.initialize``) and the hash
        secret symbols ``numba.cpython.hashing`` injects when imported; the C helpers and the
        math externals come with the target context, numba's thread pool with the library's own
        reload hook. Saving is numba's."""

        def load_overload(self, sig, target_context):
            nrt.rtsys.initialize(target_context)
            import numba.cpython.hashing  # noqa: F401 - defines the _numba_hashsecret_* symbols

            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

    return LoadingCache


def loaded_kernels() -> dict[str, int]:
    """``{"module.qualname": signatures}`` of the lazy kernels this process has loaded or compiled
    signatures of (a kernel only referred to by another, its code inlined or linked into that
    one's, has none), summed over kernels of one name: what the process paid in kernel loads."""
    with _lock:
        made = list(_made)
    loaded: dict[str, int] = {}
    for dispatcher in made:
        if dispatcher.signatures:
            name = f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}"
            loaded[name] = loaded.get(name, 0) + len(dispatcher.signatures)
    return loaded


def _prange(*args):
    """``range`` in Python; ``numba.prange`` once the kernel using it is compiled."""
    return range(*args)


#: The parallel loop of a ``parallel=True`` kernel (``numba.prange`` inside compiled code).
prange = _prange


#: The dispatcher attributes a :class:`LazyKernel` forwards (reading one makes the dispatcher).
FORWARDED = frozenset({"signatures", "targetoptions", "overloads", "nopython_signatures", "stats", "compile",
                       "inspect_types", "inspect_llvm", "inspect_asm", "inspect_cfg", "parallel_diagnostics",
                       "get_metadata", "recompile"})


class LazyKernel:
    """``numba.njit(**options)(py_func)``, made on first use (:attr:`dispatcher`)."""

    def __init__(self, py_func, options):
        functools.update_wrapper(self, py_func)
        self.py_func = py_func
        self.options = options
        self._dispatcher = None

    @property
    def dispatcher(self):
        """The numba dispatcher (made, and the kernels it refers to bound, on first use)."""
        dispatcher = self._dispatcher
        if dispatcher is None:
            numba = numba_module()
            with _lock:
                if self._dispatcher is None:
                    made = numba.njit(**self.options)(self.py_func)
                    if _loading_cache is not None and type(getattr(made, "_cache", None)) is _loading_cache.__base__:
                        made._cache.__class__ = _loading_cache  # the same cache, loaded without the refresh
                    self._dispatcher = made
                    _made.add(made)
                    _bind_references(self.py_func, numba)
                    home = sys.modules.get(self.py_func.__module__)
                    if home is not None and getattr(home, self.py_func.__name__, None) is self:
                        setattr(home, self.py_func.__name__, self._dispatcher)  # its module's callers: no detour
                dispatcher = self._dispatcher
        return dispatcher

    def __call__(self, *args, **kwargs):
        return self.dispatcher(*args, **kwargs)

    def __getattr__(self, name):
        """numba's public attributes of a dispatcher (:data:`FORWARDED`), the dispatcher made if
        need be; any other name is missing (so a tool probing attributes makes nothing)."""
        if name not in FORWARDED:
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __repr__(self):
        return f"<LazyKernel {self.__module__}.{self.__qualname__}>"


class LazyIntrinsic:
    """``numba.extending.intrinsic(typer)``, made on first use (:attr:`intrinsic`): ``typer(typingctx,
    *argument_types)`` returns ``(signature, codegen)`` as numba's intrinsics do. Only compiled
    code calls it."""

    def __init__(self, typer):
        functools.update_wrapper(self, typer)
        self.typer = typer
        self._intrinsic = None

    @property
    def intrinsic(self):
        """numba's intrinsic (made on first use)."""
        if self._intrinsic is None:
            numba_module()
            with _lock:
                if self._intrinsic is None:
                    from numba.extending import intrinsic as make_intrinsic

                    self._intrinsic = make_intrinsic(self.typer)
        return self._intrinsic

    def __call__(self, *args):
        raise TypeError(f"{self.__name__} is a numba intrinsic: only compiled code calls it")

    def __repr__(self):
        return f"<LazyIntrinsic {self.__module__}.{self.__qualname__}>"


def intrinsic(typer):
    """``numba.extending.intrinsic``, deferred: ``@intrinsic`` over a typing function gives a
    :class:`LazyIntrinsic`."""
    return LazyIntrinsic(typer)


def _compiled(value, numba):
    """numba's object for a lazy one (a kernel's dispatcher, an intrinsic, ``numba.prange``), else None."""
    if isinstance(value, LazyKernel):
        return value.dispatcher
    if isinstance(value, LazyIntrinsic):
        return value.intrinsic
    if value is _prange:
        return numba.prange
    return None


def _names(code):
    """Global and attribute names of ``code`` and of the code objects nested in it."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _names(const)
    return names


def _bind_references(func, numba) -> None:
    """Replace the lazy kernels and intrinsics (and :data:`prange`) that ``func`` reads through its
    globals, ``module.name`` attributes and closure cells by numba's objects, where numba will look."""
    names = _names(func.__code__)
    namespace = func.__globals__
    for name in names:
        value = namespace.get(name)
        if isinstance(value, types.ModuleType):
            for attr in names:
                member = _compiled(getattr(value, attr, None), numba)
                if member is not None:
                    setattr(value, attr, member)
        else:
            compiled = _compiled(value, numba)
            if compiled is not None:
                namespace[name] = compiled
    for cell in func.__closure__ or ():
        try:
            value = cell.cell_contents
        except ValueError:  # an empty cell
            continue
        if isinstance(value, (LazyKernel, LazyIntrinsic)):
            cell.cell_contents = _compiled(value, numba)


def njit(*args, **options):
    """``numba.njit``, deferred: ``@njit(**options)`` or ``@njit`` over a function gives a
    :class:`LazyKernel`."""
    if args and callable(args[0]) and len(args) == 1 and not options:
        return LazyKernel(args[0], {})
    if args:
        raise TypeError("raylab.jit.njit takes its options as keywords (no signatures)")
    return lambda func: LazyKernel(func, dict(options))
