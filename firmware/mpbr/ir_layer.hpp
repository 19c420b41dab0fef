#pragma once
// The reference INT8 operations of the inverse-rendering network (firmware side of the IR-mode
// contract): exactly the arithmetic described in models/mpbr/ir_types.hpp, which holds the
// data types (QTensor, FTensor, ConvLayer, Node, Network) shared with the array model
// (models/mpbr/systolic.*). The array's output is checked bit for bit against conv_int8() and
// run_int8(); firmware/mpbr/ir_net.* runs the trained network with them.
#include "models/mpbr/ir_types.hpp"

namespace rtlm::mpbr::ir {

// Bit-exact INT8 operations (the reference the systolic array model must equal).
QTensor conv_int8(const ConvLayer& layer, const QTensor& in);
QTensor upsample2x(const QTensor& in);  // nearest neighbour
QTensor concat(const QTensor& a, const QTensor& b);
// Runs the whole graph with the operations above; returns the output node's tensor.
QTensor run_int8(const Network& net, const QTensor& input);

}  // namespace rtlm::mpbr::ir
