"""Software prefetch: the passes ask the cache for the rows they will gather a few items
ahead (:func:`prefetch`), so that the loads of an item's neighbours find them there.

The passes run through their items in order (:func:`unsgran.numerics.blocks.block`), but
what an item gathers (an edge's two cells, a cell's three edges and neighbours) lies
wherever the numbering put it, and a gathered row that missed the first-level caches held
the loop up for its whole latency: the loads of the cell rows took about a sixth of the
first-order edge pass, those of the neighbours' rows about a seventh of the second-order
prepare pass (perf, one thread, 50k triangles; benchmarks/results/2026-12-24-gathers.md).
A prefetch is a hint: it never faults, reads or writes no value, and the results are
those of the passes without it. The passes prefetch only from the items they do not skip
(:mod:`unsgran.numerics.active`), so a mostly quiet domain pays for none of it.
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from unsgran.jit import per_item

#: Items ahead of the current one whose rows the passes prefetch.
AHEAD = 8


@intrinsic
def prefetch(typingctx, arr, i, j):
    """Ask the cache for the line that holds ``arr[i, j]`` of a 2-D array, for reading
    (LLVM's ``llvm.prefetch``: no fault, no value read; i and j are not wrapped, so a
    negative index only prefetches a line before the array)."""
    if not (isinstance(arr, types.Array) and arr.ndim == 2):
        return None
    if not (isinstance(i, types.Integer) and isinstance(j, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        aryty, ity, jty = signature.args
        ary = context.make_array(aryty)(context, builder, args[0])
        index = [context.cast(builder, v, t, types.intp) for v, t in ((args[1], ity), (args[2], jty))]
        shape = cgutils.unpack_tuple(builder, ary.shape)
        strides = cgutils.unpack_tuple(builder, ary.strides)
        ptr = cgutils.get_item_pointer2(
            context, builder, ary.data, shape, strides, aryty.layout, index, wraparound=False
        )
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]), "llvm.prefetch.p0"
        )
        # read, highest locality (keep in all cache levels), data cache
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])
        return context.get_dummy_value()

    return types.void(arr, i, j), codegen


@per_item
def prefetch_edge(e, n, edge_cells, prim, cgeo):
    """Prefetch the rows interior edge ``e + AHEAD`` gathers (of n interior edges): its two
    cells' ``prim`` row and ``cgeo`` row (two lines: 104 B)."""
    a = min(e + AHEAD, n - 1)
    left = edge_cells[a, 0]
    right = edge_cells[a, 1]
    prefetch(prim, left, 0)
    prefetch(prim, right, 0)
    prefetch(cgeo, left, 0)
    prefetch(cgeo, left, cgeo.shape[1] - 1)
    prefetch(cgeo, right, 0)
    prefetch(cgeo, right, cgeo.shape[1] - 1)


@per_item
def prefetch_cell_edges(c, n, cell_edges, eflux, egeo):
    """Prefetch the rows of the edges of cell ``c + AHEAD`` (of n cells) that the cell pass
    gathers: each edge's ``eflux`` row (two lines: 88 B) and ``egeo`` row (the internal
    friction's normals)."""
    a = min(c + AHEAD, n - 1)
    for k in range(3):
        e = cell_edges[a, k]
        prefetch(eflux, e, 0)
        prefetch(eflux, e, eflux.shape[1] - 1)
        prefetch(egeo, e, 0)


@per_item
def prefetch_neighbours(c, n, cell_edges, edge_cells, egeo, prim):
    """Prefetch the rows the prepare pass gathers for cell ``c + AHEAD`` (of n cells): each
    edge's ``egeo`` row and both its cells' ``prim`` rows (one of them the cell's own;
    across a boundary edge the other index is -1, whose prefetch touches nothing of the
    arrays)."""
    a = min(c + AHEAD, n - 1)
    for k in range(3):
        e = cell_edges[a, k]
        prefetch(egeo, e, 0)
        prefetch(prim, edge_cells[e, 0], 0)
        prefetch(prim, edge_cells[e, 1], 0)
