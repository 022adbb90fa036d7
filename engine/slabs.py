"""The geometry of the CPU scatter's binning (engine.scatter): which slab a particle belongs to, which slabs
may scatter at the same time, and which grid nodes a slab's rows are.

A slab is a tile of `width` grid nodes along each of the `axes` widest axes of a world's particles and the
whole grid along the others: in 2D slabs along the widest axis (axes = 1), in 3D columns across the two
widest (axes = 2). Slab k's digits along those axes (the widest first, most significant) are its place on
each; its colour is the parity of every digit. Two slabs of one colour differ by two or more in some digit,
so their particles' stencils (width + stencil - 1 nodes along it, less the travel allowed) never meet:
the slabs of a colour scatter in parallel with plain adds. A compact 3D body spans few slabs along one axis
(mpm3d's water three or four, the 15,625-particle cube four or five), too few to give two threads equal
shares of each colour; columns give 4-5 times as many.

Every schedule adds a node's contributions in the same order, so their sums are the same to the bit: the
colours in turn (colour_order), each slab's particles in slab order. The pool's schedule runs the major
digit's two colours as two parallel loops whose tasks each do one major slab's tiles in the colour order of
the other digits (engine.scatter), which adds in that order too, and compiles P2G twice rather than
2 ** axes times.
"""

import taichi as ti

SLAB_WIDTH_2D = 8  # grid nodes per slab of the colored (lock-free) scatter in 2D


def slab_width(dim: int, stencil: int) -> int:
    """Grid nodes per slab along each coloured axis: 8 in 2D; in 3D the narrowest that leaves a cell of travel
    (stencil + 1), since a 3D body spans fewer nodes per axis for its particles (mpm3d's water at 2 threads
    1.21x, the 15,625-particle cube 1.10x, measured against 8; 1 thread unchanged; in 2D 4-node slabs cost
    mpm128's mixed scene 9 % at 2 threads)."""
    return SLAB_WIDTH_2D if dim == 2 else stencil + 1


def slab_budget(dim: int, stencil: int) -> int:
    """Cells a particle may travel after binning before slabs of one colour could write the same node."""
    return (slab_width(dim, stencil) - stencil + 1) // 2


def coloured_axes(dim: int) -> int:
    """Axes the slabs are cut along: one in 2D (a body's slabs are many), two in 3D."""
    return 1 if dim == 2 else 2


class Slabs:
    """The slabs of a grid of at most `grid_max` nodes per axis and the ti.funcs that name them."""

    def __init__(self, dim: int, stencil: int, grid_max: int):
        self.dim, self.width, self.axes = dim, slab_width(dim, stencil), coloured_axes(dim)
        self.per_axis = 2 * ((grid_max // self.width + 3) // 2)  # even: each digit's two parities alike
        self.n = self.per_axis ** self.axes
        self.n_colours = 2 ** self.axes
        self.per_colour = self.n // self.n_colours
        self.minor = self.per_axis ** (self.axes - 1)  # slabs per digit of the major (widest) axis
        self._build()

    def _build(self):  # noqa: C901 - the ti.funcs of the slab geometry
        dim, width, c, per_axis = self.dim, self.width, self.axes, self.per_axis
        half = per_axis // 2

        @ti.func
        def widest(span, cut):
            """The c axes of largest span, the widest first (ties: the lower axis); with cut == 0 only the
            widest (the others -1: not cut, each slab spans them whole)."""
            axes = ti.Vector([-1] * c, ti.i32)
            for d in ti.static(range(dim)):
                rank = 0
                for e in ti.static(range(dim)):
                    if ti.static(e != d):
                        if span[e] > span[d] or (span[e] == span[d] and e < d):
                            rank += 1
                for i in ti.static(range(c)):
                    if ti.static(i == 0):
                        if rank == 0:
                            axes[0] = d
                    elif rank == i and cut != 0:
                        axes[i] = d
            return axes

        @ti.func
        def index(base, axes):
            """The slab of a particle whose stencil starts at node `base` (axes: its world's `widest`; an axis
            not cut gives digit 0)."""
            k = 0
            for i in ti.static(range(c)):
                a = 0
                for d in ti.static(range(dim)):
                    if d == axes[i]:
                        a = base[d] // width
                k = k * per_axis + a
            return k

        def of_colour_in(digits):
            @ti.func
            def of_colour(k, colour):
                """The k-th slab (of `digits` digits) of a colour, in slab order."""
                sl, scale, rest = 0, 1, k
                for i in ti.static(range(digits)):  # the least significant digit first
                    sl += (2 * (rest % half) + ((colour >> i) & 1)) * scale
                    rest //= half
                    scale *= per_axis
                return sl
            return of_colour

        of_colour, of_colour_minor = of_colour_in(c), of_colour_in(c - 1)

        @ti.func
        def colour(sl):
            col, rest = 0, sl
            for i in ti.static(range(c)):  # the least significant digit first (per_axis is even)
                col += (rest % 2) << i
                rest //= per_axis
            return col

        minor_per_colour = half ** (c - 1)

        @ti.func
        def colour_order(q):
            """The q-th slab in the order the colours scatter: colour by colour, each in slab order."""
            return of_colour(q % self.per_colour, q // self.per_colour)

        @ti.func
        def minor_order(m):
            """The m-th of a major slab's tiles (its other digits) in the colour order of those digits."""
            return of_colour_minor(m % minor_per_colour, m // minor_per_colour)

        @ti.func
        def rows(sl, axes, lo, hi):
            """The nodes of box [lo, hi) in slab sl: (r0, r1); none where a digit on an axis not cut is not 0."""
            r0, r1, rest = lo, hi, sl
            for i in ti.static(range(c)):  # the least significant digit first: axis axes[c - 1 - i]
                a = rest % per_axis
                rest //= per_axis
                if axes[c - 1 - i] < 0 and a != 0:
                    r1 = r0
                for d in ti.static(range(dim)):
                    if d == axes[c - 1 - i]:
                        r0[d] = ti.max(lo[d], a * width)
                        r1[d] = ti.min(hi[d], (a + 1) * width)
            return r0, r1

        self.widest, self.index, self.of_colour, self.colour = widest, index, of_colour, colour
        self.colour_order, self.minor_order, self.rows = colour_order, minor_order, rows
