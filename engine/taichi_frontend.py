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

Two more of the front end's costs are a standard library's slow paths for what is a line's own text:

- `short_lines_as_they_are`: an excerpt's lines go through `textwrap.TextWrapper(width=80).wrap`, which
  splits every line into chunks by a regular expression and joins them again (about 15 us a line, two lines
  an excerpt; 0.3 s of a block-drop build). For one printable line of at most `width` characters that is the
  line without its trailing spaces (nothing for a blank line), which is what it now takes; longer lines,
  and lines with tabs or other unprintable characters, still go through textwrap.
- `class_check_from_linecache`: every `@ti.kernel` asks whether it is defined in a class body by reading
  the defining frame's line with `inspect.getframeinfo`, whose module lookup walks every loaded module for a
  frame (about 1-2 ms a kernel, ~100 kernels a solver build). It now reads that line from `linecache`, the
  same lines `inspect` reads.

With VERIFY each of them also computes the answer the slow way and counts any difference.
"""

from __future__ import annotations

import linecache
import sys

MAX_ENTRIES = 200_000  # about 300 bytes each; cleared when full
STATS = {"hits": 0, "misses": 0, "mismatches": 0}
SOURCE_STATS = {"hits": 0, "misses": 0, "mismatches": 0}
WRAP_STATS = {"short": 0, "wrapped": 0, "mismatches": 0}  # lines taken as they are, through textwrap
CLASS_STATS = {"checks": 0, "mismatches": 0}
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


def _plain_options(w) -> bool:
    """A TextWrapper with textwrap's defaults but for its width (as Taichi's: TextWrapper(width=80))."""
    return (w.width > 0 and not w.initial_indent and not w.subsequent_indent and w.expand_tabs
            and w.replace_whitespace and w.drop_whitespace and not w.fix_sentence_endings
            and w.max_lines is None)


def short_lines_as_they_are() -> bool:
    """Give Taichi's excerpts a TextWrapper that takes a short printable line as it is (once); False where
    the front end's layout is not the one expected.

    Exact: in a printable line (no tab, newline or other whitespace but the space) of at most `width`
    characters every chunk fits on the first line, whose leading spaces textwrap keeps; of its whitespace
    it drops only the run at the end, one chunk; a blank line gives no line at all."""
    try:
        from taichi.lang.ast import ast_transformer_utils as utils
    except ImportError:
        return False
    base = getattr(utils, "TextWrapper", None)
    if base is None:
        return False
    if not getattr(base, "short_lines_as_they_are", False):
        utils.TextWrapper = short_lines_wrapper(base)
    return True


def short_lines_wrapper(base: type) -> type:
    """A subclass of TextWrapper `base` whose wrap takes a short printable line as it is."""

    class ShortLinesAsTheyAre(base):
        short_lines_as_they_are = True

        def wrap(self, text):
            if len(text) <= self.width and text.isprintable() and _plain_options(self):
                line = text.rstrip(" ")
                lines = [line] if line else []
                WRAP_STATS["short"] += 1
                if VERIFY and lines != base.wrap(self, text):
                    WRAP_STATS["mismatches"] += 1
                return lines
            WRAP_STATS["wrapped"] += 1
            return base.wrap(self, text)

    return ShortLinesAsTheyAre


def class_check_from_linecache() -> bool:
    """Replace Taichi's check of whether a kernel is defined in a class body (once) by one that reads the
    defining frame's line from linecache; False where the front end's layout is not the one expected."""
    try:
        from taichi.lang import kernel_impl
    except ImportError:
        return False
    patterns = getattr(kernel_impl, "_KERNEL_CLASS_STACKFRAME_STMT_RES", None)
    if patterns is None:
        return False

    def from_linecache(original):
        def inside_class(level_of_class_stackframe):
            """Whether the statement at frame `level_of_class_stackframe` (counted from this call, as
            Taichi's own) is a class or a `data_oriented` decorator: the line `inspect.getframeinfo` gives as
            its context, from the same lines (`linecache`, with the frame's globals for a module's loader)."""
            try:
                frame = sys._getframe(level_of_class_stackframe)
                lines = linecache.getlines(frame.f_code.co_filename, frame.f_globals)
                if lines:
                    line = lines[max(0, min(frame.f_lineno - 1, len(lines) - 1))].strip()
                    found = any(p.match(line) for p in patterns)
                else:
                    found = False
            except Exception:  # as Taichi's: no frame or no source, not in a class
                found = False
            CLASS_STATS["checks"] += 1
            if VERIFY and found != original(level_of_class_stackframe + 1):
                CLASS_STATS["mismatches"] += 1
            return found

        return inside_class

    return _install(kernel_impl, "_inside_class", from_linecache)
