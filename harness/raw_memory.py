"""Loads and stores at raw addresses inside compiled (numba) code, and an array's address.

The recorder's compiled kernels (harness.csv_text, harness.row_gather) address their buffers by
address rather than pass arrays down: an array passed into an inlined helper costs numba two
atomic reference-count updates per call, which cost more than the work of a value. The caller
keeps the arrays alive and the accesses in bounds. `AVAILABLE` is False without numba (or with
`STEWART_NO_NUMBA=1`); nothing here is defined then, and the callers use their numpy paths.
Values keep their native byte order (a word stored is the bytes loaded), so the callers' text is
the same on any host. numba's cache of a caller is keyed on the caller's own file: after a
change here, touch csv_text.py and row_gather.py (or remove their __pycache__).
"""

from __future__ import annotations

import os

AVAILABLE = False
if os.environ.get("STEWART_NO_NUMBA", "").strip() in ("", "0"):
    try:
        import numba  # noqa: F401
        from llvmlite import ir
        from numba import types
        from numba.extending import intrinsic

        AVAILABLE = True
    except Exception:  # ImportError, or a broken llvmlite
        AVAILABLE = False

if AVAILABLE:

    def _pointer(builder, address, llvm_type):
        return builder.inttoptr(address, llvm_type.as_pointer())

    def _store_int(bits: int):
        """put(address, value): the low `bits` bits of an integer value, unaligned."""

        def put(typingctx, address, value):
            def codegen(context, builder, signature, args):
                value = builder.trunc(args[1], ir.IntType(bits)) if bits < 64 else args[1]
                builder.store(value, _pointer(builder, args[0], ir.IntType(bits)), align=1)
                return context.get_dummy_value()

            return types.void(types.int64, types.int64 if bits < 64 else types.uint64), codegen

        return intrinsic(put)

    def _load(numba_type, llvm_type):
        """get(address): one value of that type, unaligned."""

        def get(typingctx, address):
            def codegen(context, builder, signature, args):
                return builder.load(_pointer(builder, args[0], llvm_type), align=1)

            return numba_type(types.int64), codegen

        return intrinsic(get)

    put8 = _store_int(8)
    put16 = _store_int(16)
    put64 = _store_int(64)
    get64 = _load(types.uint64, ir.IntType(64))
    get_float64 = _load(types.float64, ir.DoubleType())
    get_int32 = _load(types.int32, ir.IntType(32))
    get_int64 = _load(types.int64, ir.IntType(64))
    get_uint8 = _load(types.uint8, ir.IntType(8))

    @intrinsic
    def put_float64(typingctx, address, value):
        def codegen(context, builder, signature, args):
            builder.store(args[1], _pointer(builder, args[0], ir.DoubleType()), align=1)
            return context.get_dummy_value()

        return types.void(types.int64, types.float64), codegen

    @intrinsic
    def address(typingctx, array):
        """The address of an array's first element (int64)."""

        def codegen(context, builder, signature, args):
            data = context.make_array(signature.args[0])(context, builder, args[0]).data
            return builder.ptrtoint(data, ir.IntType(64))

        return types.int64(array), codegen

    @intrinsic
    def leading_zeros(typingctx, value):
        """The number of leading zero bits of a uint64 (64 for 0)."""

        def codegen(context, builder, signature, args):
            return builder.zext(builder.ctlz(args[0], ir.Constant(ir.IntType(1), 0)), ir.IntType(64))

        return types.int64(types.uint64), codegen
