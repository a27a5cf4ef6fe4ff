"""Calls from the fused kernel into a plugin's compiled law (core.plugins), by address.

A plugin's control law or contact model is compiled on its own, by core.plugins, into a
C-callable function ``void f(double *in, double *out)``; the kernel holds only its
address (an int64 in the parameter record, set by core.records.pack from the registry
of this process, never from outside). :func:`call_native` copies a tuple of doubles
into a buffer on the stack, calls the function through the address and returns the
outputs as a tuple: no allocation, no Python, no GIL, and the kernel itself is
compiled once and cached like any other (the plugin changes data, not code).

The address is the one unsafe thing here: a stale or foreign one would crash the
process. pack writes it from the registry only, so a parameter set received from the
API or a file can name a plugin but never give its address.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _native_call(n_out: int):
    """An intrinsic ``f(addr, ins) -> n_out doubles`` for a C function at ``addr``."""

    @intrinsic
    def call(typingctx, addr, ins):
        if not isinstance(addr, types.Integer) or not isinstance(ins, types.UniTuple) \
                or ins.dtype != types.float64:
            return None
        sig = types.UniTuple(types.float64, n_out)(addr, ins)

        def codegen(context, builder, signature, args):
            address, values = args
            dbl = ir.DoubleType()
            n_in = len(signature.args[1])
            i32 = ir.IntType(32)
            buf_in = cgutils.alloca_once(builder, dbl, size=n_in)
            buf_out = cgutils.alloca_once(builder, dbl, size=n_out)
            for i in range(n_in):
                builder.store(builder.extract_value(values, i), builder.gep(buf_in, [ir.Constant(i32, i)]))
            fnty = ir.FunctionType(ir.VoidType(), [dbl.as_pointer(), dbl.as_pointer()])
            fn = builder.inttoptr(address, fnty.as_pointer())
            builder.call(fn, [buf_in, buf_out])
            out = [builder.load(builder.gep(buf_out, [ir.Constant(i32, i)])) for i in range(n_out)]
            return context.make_tuple(builder, signature.return_type, out)

        return sig, codegen

    return call


# the layouts of core.plugins: a side's law returns its command and its state; a
# contact model its force and its state
LAW_STATE = 4      # state variables of each side's law
LAW_PARAMS = 8     # parameters of a controller plugin
CONTACT_STATE = 2  # state variables of a contact model
CONTACT_PARAMS = 8  # parameters of a contact model
call_law = _native_call(1 + LAW_STATE)
call_contact = _native_call(1 + CONTACT_STATE)
