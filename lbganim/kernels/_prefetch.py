"""A software prefetch for numba kernels (LLVM's ``llvm.prefetch``).

The cell kernel reads each site's rows of the per-site arrays (candidate lists, sites,
statistics) in bucket order, which is not index order, and each cell's ends of the prefix
tables' rows (one row each 30 KB at 1280 px). Waiting for those cache misses one by one
was about a quarter of a cell's time on a 1280x720 frame; asked for ahead, they arrive
while the cell before is computed. A prefetch is a hint: it changes no result.
"""
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def prefetch(typingctx, arr, i, j):
    """Ask for the cache line of ``arr[i, j]`` (``arr[i, j, 0]`` of a 3-d array) for reading.

    No bounds check: the indices must lie inside the array (a prefetch of any address is
    harmless to the hardware, but the caller's indices should name data it will read).
    """
    if not isinstance(arr, types.Array) or arr.ndim < 2:
        return None
    sig = types.void(arr, i, j)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        inds = [context.cast(builder, args[1], signature.args[1], types.intp),
                context.cast(builder, args[2], signature.args[2], types.intp)]
        inds += [context.get_constant(types.intp, 0)] * (aryty.ndim - 2)
        ptr = cgutils.get_item_pointer2(context, builder, data=ary.data,
                                        shape=cgutils.unpack_tuple(builder, ary.shape),
                                        strides=cgutils.unpack_tuple(builder, ary.strides),
                                        layout=aryty.layout, inds=inds, wraparound=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            "llvm.prefetch.p0")
        # read (0), keep in all cache levels (3), data cache (1)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen
