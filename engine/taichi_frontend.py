"""Taichi's Python front end, made cheaper where it repeats itself.

Taichi 1.7 turns a kernel's Python AST into its IR on every first launch in a process, cached kernels
included (the offline cache is keyed on that IR). For every statement it formats a source excerpt for error
messages (`ASTTransformerContext.get_pos_info`: the line, a caret line under the node, both through
`textwrap`), and it formats the same excerpts again for every inlined call of a `ti.func` and every
`ti.static` unrolling: about half of the front end's time. `memoize_pos_info` keeps each excerpt once per
process, keyed on everything the excerpt is made of (file, offsets, node kind and span, and the source lines
themselves), so the text, and the IR and cache keys built from it, are what Taichi makes itself.

It also reads each function's source once (`memoize_sources`): Taichi reads it with `inspect.getsourcelines`
(a tokenize of the file's lines) at every inlined call of a `ti.func`, 295 reads of 68 functions in the
first point of the block drop (0.10 s of its front end). The memo is keyed on the function's code object,
whose source cannot change while the code runs.
"""

from __future__ import annotations

MAX_ENTRIES = 200_000  # about 300 bytes each; cleared when full
STATS = {"hits": 0, "misses": 0, "mismatches": 0}
SOURCE_STATS = {"hits": 0, "misses": 0, "mismatches": 0}
VERIFY = False  # True: every hit is formatted again by Taichi and compared (STATS["mismatches"]; the tests)


def _lookup(cache: dict, key, compute, stats: dict):
    """cache[key], computed by compute() on a miss (the cache cleared when full); with VERIFY every hit is
    computed again and compared (stats["mismatches"])."""
    value = cache.get(key)
    if value is None:
        stats["misses"] += 1
        if len(cache) >= MAX_ENTRIES:
            cache.clear()
        value = cache[key] = compute()
    else:
        stats["hits"] += 1
        if VERIFY and compute() != value:
            stats["mismatches"] += 1
    return value


def _install(owner, name: str, memoized) -> bool:
    """Replace owner.name by memoized(original) once; False where owner has no such attribute."""
    original = getattr(owner, name, None)
    if original is None or getattr(original, "memoized", False):
        return original is not None
    wrapper = memoized(original)
    wrapper.memoized, wrapper.original = True, original
    setattr(owner, name, wrapper)
    return True


def memoize_pos_info() -> bool:
    """Install the memo on Taichi's front end (once); False where its layout is not the one expected."""
    try:
        from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
    except ImportError:
        return False

    def memoized(original):
        cache: dict = {}

        def get_pos_info(self, node):
            lo, hi = node.lineno, node.end_lineno
            body = getattr(node, "body", None)
            first = body[0].lineno if isinstance(body, list) and body and hasattr(body[0], "lineno") else None
            key = (self.file, self.lineno_offset, self.indent, self.func.func.__name__, type(node).__name__, lo,
                   hi, node.col_offset, node.end_col_offset, first, tuple(self.src[lo - 1:hi]))
            return _lookup(cache, key, lambda: original(self, node), STATS)

        return get_pos_info

    return _install(ASTTransformerContext, "get_pos_info", memoized)


def memoize_sources() -> bool:
    """Install the memo on Taichi's reading of a kernel's or function's source (once); False where its
    layout is not the one expected."""
    try:
        from taichi.lang import kernel_impl
    except ImportError:
        return False

    def memoized(original):
        cache: dict = {}

        def getsourcelines(fn):
            code = getattr(fn, "__code__", None)
            if code is None:
                return original(fn)
            lines, start = _lookup(cache, code, lambda: original(fn), SOURCE_STATS)
            return list(lines), start

        return getsourcelines

    return _install(kernel_impl, "getsourcelines", memoized)
