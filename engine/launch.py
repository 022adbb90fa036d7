"""Kernel launches without Taichi's per-call Python argument handling.

A Taichi 1.7 kernel call spends about 16 us in Python before the kernel starts (argument checks, the
template lookup, a fresh launch context) and 16 us more for each NumPy array argument; on this 2-core VM a
substep of the 6,400-particle block drop is about 0.45 ms of kernel work, and every output frame launches
`frame_end` once, so those 35 us are 8 % of a substep and a third of a frame's cost outside the substeps.
The engine's hot kernels are always called with the same few long-lived NumPy arrays (engine.worlds'
`WorldArgs`) and some scalars, so `fast(kernel)` keeps one launch context per set of arrays, made by the
first call through Taichi (which compiles the kernel), and afterwards only sets the scalar arguments and
launches the compiled kernel: 3.3 us against 37 us for a kernel of an int and an array
(`benchmarks/loop_cost.py`).

Only positional int, float and NumPy-array arguments take the fast path; anything else (templates, vectors,
keyword arguments, a non-contiguous array) goes through Taichi's own call. The fast path reads Taichi's
internals (`Kernel.compiled_kernels`, `Program.compile_kernel`, `launch_kernel`), which the taichi<1.8 pin
in pyproject.toml holds fixed; where they are missing the kernel is called as Taichi would.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

MAX_CONTEXTS = 8  # sets of arrays one kernel keeps a launch context for, the oldest dropped first


class FastKernel:
    """A Taichi kernel whose repeated calls with the same NumPy arrays skip Taichi's Python argument handling.

    The arrays must stay alive and keep their buffers (the context holds their addresses): this object
    keeps a reference to each, and NumPy refuses to resize an array something else refers to."""

    def __init__(self, kernel: Callable):
        self.kernel = kernel
        self._primal = getattr(kernel, "_primal", None)
        self._contexts: dict[tuple, tuple] = {}  # array ids -> (context, compiled, program, setters, arrays)
        self._kinds = self._argument_kinds()
        self._arrays_at = tuple(i for i, k in enumerate(self._kinds or ()) if k == "array")

    def _argument_kinds(self) -> tuple[str, ...] | None:
        """'int', 'float' or 'array' per argument; None when some argument cannot take the fast path."""
        if self._primal is None:
            return None
        try:
            from taichi.lang.util import cook_dtype
            from taichi.types import ndarray_type, primitive_types
            from taichi.types.utils import is_signed

            arguments = self._primal.arguments
        except (ImportError, AttributeError):  # another Taichi than the pinned one: its own call
            return None
        kinds = []
        for arg in arguments:
            a = arg.annotation
            if id(a) in primitive_types.integer_type_ids and is_signed(cook_dtype(a)):
                kinds.append("int")
            elif id(a) in primitive_types.real_type_ids:
                kinds.append("float")
            elif isinstance(a, ndarray_type.NdarrayType) and (a.dtype is None
                                                               or id(a.dtype) in primitive_types.type_ids):
                kinds.append("array")
            else:
                return None
        return tuple(kinds)

    def __call__(self, *args):
        kinds = self._kinds
        if kinds is None or len(args) != len(kinds):
            return self.kernel(*args)
        at = self._arrays_at  # the arrays' ids (a generator for one array cost a microsecond a launch)
        key = (id(args[at[0]]),) if len(at) == 1 else tuple(id(args[i]) for i in at)
        entry = self._contexts.get(key)
        if entry is None:
            if len(self._contexts) >= MAX_CONTEXTS:  # the arrays of a finished simulation: let them go
                del self._contexts[next(iter(self._contexts))]
            self.kernel(*args)  # compiles (or loads) the kernel through Taichi, and runs this call
            try:
                self._prepare(key, args)
            except (AttributeError, KeyError, TypeError):  # Taichi's internals not as pinned: its own call
                self._kinds = None
            return None
        ctx, compiled, prog, setters, arrays = entry
        if ctx is None:  # a device that rewrites the context's array addresses: a fresh context per call
            ctx = self._context(compiled[1], args)
            compiled = compiled[0]
            setters = [(i, getattr(ctx, name)) for i, name in setters]
        for i, setter in setters:
            setter((i,), args[i])
        prog.launch_kernel(compiled, ctx)
        return None

    def _prepare(self, key: tuple, args: tuple) -> None:
        """The launch context of these arrays, for the calls after the first."""
        from taichi._lib import core as _ti_core
        from taichi.lang import impl

        arrays = [a for a, k in zip(args, self._kinds, strict=True) if k == "array"]
        if not all(isinstance(a, np.ndarray) and a.flags.c_contiguous for a in arrays):
            self._kinds = None  # not what the fast path handles: every call through Taichi
            return
        prog = impl.get_runtime().prog
        instance, _ = self._primal.mapper.lookup(args)
        t_kernel = self._primal.compiled_kernels[(self._primal.func, instance, self._primal.autodiff_mode)]
        compiled = prog.compile_kernel(prog.config(), prog.get_device_caps(), t_kernel)  # Taichi's cached one
        setters = [(i, "set_arg_int" if k == "int" else "set_arg_float")
                   for i, k in enumerate(self._kinds) if k != "array"]
        if impl.current_cfg().arch in (_ti_core.Arch.x64, _ti_core.Arch.arm64):
            # the CPU launcher reads the host arrays where they are: one context serves every call
            ctx = self._context(t_kernel, args)
            setters = [(i, getattr(ctx, name)) for i, name in setters]
            self._contexts[key] = (ctx, compiled, prog, setters, arrays)
        else:  # a GPU launcher copies host arrays to the device and points the context there
            self._contexts[key] = (None, (compiled, t_kernel), prog, setters, arrays)

    def _context(self, t_kernel, args: tuple):
        ctx = t_kernel.make_launch_context()
        for i, k in enumerate(self._kinds):
            if k == "array":
                a = args[i]
                ctx.set_arg_external_array_with_shape((i,), int(a.ctypes.data), a.nbytes, a.shape, 0)
        return ctx


def fast(kernel: Callable) -> FastKernel:
    """`kernel` wrapped for cheap repeated launches (see the module docstring)."""
    return FastKernel(kernel)
