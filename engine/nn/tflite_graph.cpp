#include "engine/nn/tflite_graph.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>

#include <Eigen/Core>
#include <fmt/format.h>
#include <xnnpack.h>

#include "engine/nn/tflite_subset_generated.h"
#include "platform/errors.hpp"

namespace handcap::nn {
namespace fb = handcap::tflite;

namespace {

// TFLite builtin operator codes (the format's BuiltinOperator enum).
enum Op : int32_t {
  kAdd = 0,
  kAveragePool2d = 1,
  kConcatenation = 2,
  kConv2d = 3,
  kDepthwiseConv2d = 4,
  kDequantize = 6,
  kFullyConnected = 9,
  kLogistic = 14,
  kMaxPool2d = 17,
  kReshape = 22,
  kResizeBilinear = 23,
  kPad = 34,
  kMean = 40,
  kPrelu = 54,
};

constexpr int kMaxRank = 4;
constexpr std::size_t kMaxElements = std::size_t{1} << 26;
constexpr int kMaxDim = 1 << 16;
constexpr uint32_t kNoValue = XNN_INVALID_VALUE_ID;

// XNNPACK may read up to XNN_EXTRA_BYTES past the end of an input.
constexpr std::size_t kExtraFloats = (XNN_EXTRA_BYTES + sizeof(float) - 1) / sizeof(float);

void ensure_xnnpack() {
  static std::once_flag once;
  static xnn_status status = xnn_status_uninitialized;
  std::call_once(once, [] { status = xnn_initialize(nullptr); });
  if (status != xnn_status_success) throw std::runtime_error("XNNPACK cannot run on this CPU (xnn_initialize failed)");
}

struct Activation {
  float min = -std::numeric_limits<float>::infinity();
  float max = std::numeric_limits<float>::infinity();
};

}  // namespace

struct TfliteGraph::Impl {
  std::string name;
  std::vector<TensorInfo> inputs, outputs;
  std::vector<std::vector<float>> input_buffers, output_buffers;
  std::vector<std::vector<float>> constants;  // fp32 copies of every constant used
  std::vector<std::vector<size_t>> xnn_dims;
  xnn_runtime_t runtime = nullptr;

  ~Impl() {
    if (runtime) xnn_delete_runtime(runtime);
  }

  [[noreturn]] void fail(const std::string& reason) const { throw InputError(fmt::format("{}: {}", name, reason)); }
};

namespace {

// Builds the XNNPACK subgraph from the verified model (one pass over the operators).
class Builder {
 public:
  Builder(TfliteGraph::Impl& g, const fb::Model& model) : g_(g), model_(model) {}

  void build() {
    if (!model_.subgraphs() || model_.subgraphs()->size() < 1) g_.fail("no subgraph");
    sg_ = model_.subgraphs()->Get(0);
    if (!sg_ || !sg_->tensors() || !sg_->operators() || !sg_->inputs() || !sg_->outputs()) g_.fail("incomplete subgraph");
    const auto n_tensors = static_cast<int>(tensors().size());
    values_.assign(static_cast<size_t>(n_tensors), kNoValue);
    shapes_.resize(static_cast<size_t>(n_tensors));
    for (int t = 0; t < n_tensors; ++t) shapes_[static_cast<size_t>(t)] = read_shape(t);

    plan_externals();
    if (xnn_create_subgraph(next_external_, 0, &subgraph_) != xnn_status_success) g_.fail("XNNPACK refused the graph");
    try {
      define_externals();
      const auto& ops = operators();
      for (flatbuffers::uoffset_t i = 0; i < ops.size(); ++i) define_operator(static_cast<int>(i), op_at(i));
      for (const auto& out : pending_outputs_)
        if (!produced_[out]) g_.fail(fmt::format("output tensor {} is never computed", out));
      xnn_runtime_t rt = nullptr;
      if (xnn_create_runtime_v2(subgraph_, nullptr, 0, &rt) != xnn_status_success)
        g_.fail("XNNPACK could not build a runtime for the graph");
      g_.runtime = rt;
    } catch (...) {
      xnn_delete_subgraph(subgraph_);
      throw;
    }
    xnn_delete_subgraph(subgraph_);
    bind();
  }

 private:
  struct Placement {
    int output = 0;          // which graph output buffer
    std::size_t offset = 0;  // floats into it
  };

  // The subgraph's parts, present (build() checked it; the checks here
  // keep every access visibly non-null).
  template <class T>
  const T& present(const T* p, const char* what) const {
    if (!p) g_.fail(fmt::format("incomplete subgraph ({})", what));
    return *p;
  }
  const fb::SubGraph& subgraph() const { return present(sg_, "subgraph"); }
  using Tensors = flatbuffers::Vector<flatbuffers::Offset<fb::Tensor>>;
  using Operators = flatbuffers::Vector<flatbuffers::Offset<fb::Operator>>;
  using Indices = flatbuffers::Vector<int32_t>;
  const Tensors& tensors() const { return present(subgraph().tensors(), "tensors"); }
  const Operators& operators() const { return present(subgraph().operators(), "operators"); }
  const Indices& graph_inputs() const { return present(subgraph().inputs(), "inputs"); }
  const Indices& graph_outputs() const { return present(subgraph().outputs(), "outputs"); }
  const fb::Operator& op_at(flatbuffers::uoffset_t i) const { return present(operators().Get(i), "operator"); }

  std::string name_of(int t) const {
    const flatbuffers::String* n = tensor(t).name();
    return n ? std::string(n->c_str(), n->size()) : std::string();
  }

  const fb::Tensor& tensor(int t) const {
    if (t < 0 || t >= static_cast<int>(tensors().size())) g_.fail(fmt::format("tensor index {} out of range", t));
    return present(tensors().Get(static_cast<flatbuffers::uoffset_t>(t)), "tensor");
  }

  std::vector<int> read_shape(int t) const {
    const auto& ten = tensor(t);
    std::vector<int> shape;
    if (ten.shape()) {
      if (ten.shape()->size() > kMaxRank) g_.fail(fmt::format("tensor {}: rank {} above {}", t, ten.shape()->size(), kMaxRank));
      std::size_t n = 1;
      for (const int d : *ten.shape()) {
        if (d < 1 || d > kMaxDim) g_.fail(fmt::format("tensor {}: dimension {} out of range", t, d));
        n *= static_cast<std::size_t>(d);
        if (n > kMaxElements) g_.fail(fmt::format("tensor {}: too many elements", t));
        shape.push_back(d);
      }
    }
    return shape;
  }

  static std::size_t elements(const std::vector<int>& shape) {
    std::size_t n = 1;
    for (const int d : shape) n *= static_cast<std::size_t>(d);
    return n;
  }

  // The raw bytes of a constant tensor, or an empty span for a computed one.
  std::span<const uint8_t> buffer_of(int t) const {
    const uint32_t b = tensor(t).buffer();
    const auto* buffers = model_.buffers();
    if (b == 0 || !buffers) return {};
    if (b >= buffers->size()) g_.fail(fmt::format("tensor {}: buffer {} out of range", t, b));
    const auto* data = present(buffers->Get(b), "buffer").data();
    if (!data || data->size() == 0) return {};
    return {data->data(), data->size()};
  }

  // fp32 values of a FLOAT32 or FLOAT16 constant, checked against its shape.
  std::vector<float> float_constant(int t) const {
    const auto bytes = buffer_of(t);
    const std::size_t n = elements(shapes_[static_cast<size_t>(t)]);
    std::vector<float> v(n + kExtraFloats, 0.0f);
    if (tensor(t).type() == fb::TensorType::FLOAT32) {
      if (bytes.size() != n * 4) g_.fail(fmt::format("tensor {}: {} bytes for {} floats", t, bytes.size(), n));
      std::memcpy(v.data(), bytes.data(), n * 4);
    } else if (tensor(t).type() == fb::TensorType::FLOAT16) {
      if (bytes.size() != n * 2) g_.fail(fmt::format("tensor {}: {} bytes for {} halves", t, bytes.size(), n));
      for (std::size_t i = 0; i < n; ++i) {
        uint16_t h;
        std::memcpy(&h, bytes.data() + 2 * i, 2);
        v[i] = static_cast<float>(Eigen::numext::bit_cast<Eigen::half>(h));
      }
    } else {
      g_.fail(fmt::format("tensor {}: constant of unsupported type {}", t, static_cast<int>(tensor(t).type())));
    }
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(v[i])) g_.fail(fmt::format("tensor {}: non-finite constant", t));
    return v;
  }

  std::vector<int32_t> int_constant(int t, std::size_t expected) const {
    const auto bytes = buffer_of(t);
    if (tensor(t).type() != fb::TensorType::INT32 || bytes.size() != expected * 4)
      g_.fail(fmt::format("tensor {}: expected {} int32 constants", t, expected));
    std::vector<int32_t> v(expected);
    std::memcpy(v.data(), bytes.data(), expected * 4);
    return v;
  }

  // Graph inputs, graph outputs, and the inputs of an output-laying
  // CONCATENATION get external ids.
  void plan_externals() {
    const auto& ops = operators();
    produced_.assign(values_.size(), false);
    for (const int t : graph_inputs()) {
      tensor(t);
      if (tensor(t).type() != fb::TensorType::FLOAT32) g_.fail("input tensor is not float32");
      external_of_[t] = next_external_++;
      g_.inputs.push_back({name_of(t), shapes_[static_cast<size_t>(t)],
                           elements(shapes_[static_cast<size_t>(t)])});
      produced_[static_cast<size_t>(t)] = true;
    }
    int out_index = 0;
    for (const int t : graph_outputs()) {
      tensor(t);
      g_.outputs.push_back({name_of(t), shapes_[static_cast<size_t>(t)],
                            elements(shapes_[static_cast<size_t>(t)])});
      pending_outputs_.push_back(static_cast<size_t>(t));
      // Produced by a concatenation that only lays its inputs side by side?
      bool laid = false;
      for (flatbuffers::uoffset_t i = 0; i < ops.size() && !laid; ++i) {
        const auto& op = op_at(i);
        const auto* op_outs = op.outputs();
        if (opcode(op) != kConcatenation || !op_outs || op_outs->size() != 1 || op_outs->Get(0) != t || !op.inputs())
          continue;
        const auto* opt = op.builtin_options_as_ConcatenationOptions();
        const auto& shape = shapes_[static_cast<size_t>(t)];
        int axis = opt ? opt->axis() : 0;
        if (axis < 0) axis += static_cast<int>(shape.size());
        if (axis < 0 || axis >= static_cast<int>(shape.size())) g_.fail(fmt::format("operator {}: bad axis", i));
        for (int d = 0; d < axis; ++d)
          if (shape[static_cast<size_t>(d)] != 1) g_.fail(fmt::format("operator {}: concatenation inside the graph", i));
        if (opt && opt->fused_activation_function() != fb::ActivationFunctionType::NONE)
          g_.fail(fmt::format("operator {}: activated concatenation", i));
        std::size_t offset = 0;
        for (const int in : present(op.inputs(), "operator inputs")) {
          tensor(in);
          const auto& s = shapes_[static_cast<size_t>(in)];
          if (s.size() != shape.size()) g_.fail(fmt::format("operator {}: ranks differ", i));
          for (std::size_t d = 0; d < s.size(); ++d)
            if (static_cast<int>(d) != axis && s[d] != shape[d]) g_.fail(fmt::format("operator {}: shapes differ", i));
          if (external_of_.count(in)) g_.fail(fmt::format("operator {}: input used twice", i));
          external_of_[in] = next_external_++;
          placement_[in] = {out_index, offset};
          offset += elements(s);
        }
        if (offset != elements(shape)) g_.fail(fmt::format("operator {}: sizes do not add up", i));
        laid_ops_.push_back(static_cast<int>(i));
        laid = true;
      }
      if (!laid) {
        if (external_of_.count(t)) g_.fail("a tensor is both input and output");
        external_of_[t] = next_external_++;
        placement_[t] = {out_index, 0};
      }
      ++out_index;
    }
  }

  int32_t opcode(const fb::Operator& op) const {
    const auto* codes = model_.operator_codes();
    if (!codes || op.opcode_index() >= codes->size()) g_.fail("operator code index out of range");
    const auto* c = codes->Get(op.opcode_index());
    return std::max<int32_t>(c->deprecated_builtin_code(), c->builtin_code());
  }

  uint32_t define_value(int t, const float* data, uint32_t external, uint32_t flags) {
    auto& dims = g_.xnn_dims.emplace_back();
    for (const int d : shapes_[static_cast<size_t>(t)]) dims.push_back(static_cast<size_t>(d));
    return define_dims(dims, data, external, flags);
  }

  uint32_t define_dims(const std::vector<size_t>& dims, const float* data, uint32_t external, uint32_t flags) {
    uint32_t id = kNoValue;
    if (xnn_define_tensor_value(subgraph_, xnn_datatype_fp32, dims.size(), dims.data(), data, external, flags, &id) !=
        xnn_status_success)
      g_.fail("XNNPACK refused a tensor");
    return id;
  }

  void define_externals() {
    for (const auto& [t, ext] : external_of_) {
      const auto& inputs = graph_inputs();
      const bool is_input = std::find(inputs.begin(), inputs.end(), t) != inputs.end();
      values_[static_cast<size_t>(t)] =
          define_value(t, nullptr, ext, is_input ? XNN_VALUE_FLAG_EXTERNAL_INPUT : XNN_VALUE_FLAG_EXTERNAL_OUTPUT);
    }
  }

  // The value of an operator input: computed earlier, or a constant defined now.
  uint32_t input_value(int t) {
    auto& v = values_[static_cast<size_t>(t)];
    if (v != kNoValue && produced_[static_cast<size_t>(t)]) return v;
    if (buffer_of(t).empty()) g_.fail(fmt::format("tensor {} is read before it is computed", t));
    if (v != kNoValue) return v;
    g_.constants.push_back(float_constant(t));
    v = define_value(t, g_.constants.back().data(), XNN_INVALID_VALUE_ID, 0);
    produced_[static_cast<size_t>(t)] = true;
    return v;
  }

  // The value an operator writes: external, or internal.
  uint32_t output_value(int t) {
    if (produced_[static_cast<size_t>(t)]) g_.fail(fmt::format("tensor {} is written twice", t));
    auto& v = values_[static_cast<size_t>(t)];
    if (v == kNoValue) v = define_value(t, nullptr, XNN_INVALID_VALUE_ID, 0);
    produced_[static_cast<size_t>(t)] = true;
    return v;
  }

  Activation activation(fb::ActivationFunctionType a, int op) const {
    switch (a) {
      case fb::ActivationFunctionType::NONE: return {};
      case fb::ActivationFunctionType::RELU: return {0.0f, std::numeric_limits<float>::infinity()};
      case fb::ActivationFunctionType::RELU6: return {0.0f, 6.0f};
      case fb::ActivationFunctionType::RELU_N1_TO_1: return {-1.0f, 1.0f};
      default: g_.fail(fmt::format("operator {}: unsupported fused activation", op));
    }
  }

  // TFLite SAME padding: as much as needed for ceil(in / stride) outputs,
  // the smaller half before.
  static void same_padding(int in, int kernel, int stride, int dilation, uint32_t& before, uint32_t& after) {
    const int effective = (kernel - 1) * dilation + 1;
    const int out = (in + stride - 1) / stride;
    const int total = std::max((out - 1) * stride + effective - in, 0);
    before = static_cast<uint32_t>(total / 2);
    after = static_cast<uint32_t>(total - total / 2);
  }

  const std::vector<int>& shape_of(int t) const { return shapes_[static_cast<size_t>(t)]; }

  void expect_rank(int t, std::size_t rank, int op) const {
    if (shape_of(t).size() != rank) g_.fail(fmt::format("operator {}: tensor {} has rank {}, expected {}", op, t, shape_of(t).size(), rank));
  }

  void define_operator(int index, const fb::Operator& op) {
    const int32_t code = opcode(op);
    if (std::find(laid_ops_.begin(), laid_ops_.end(), index) != laid_ops_.end()) {
      for (const int in : present(op.inputs(), "operator inputs"))
        if (!produced_[static_cast<size_t>(in)]) g_.fail(fmt::format("operator {}: input not computed", index));
      produced_[static_cast<size_t>(present(op.outputs(), "operator outputs").Get(0))] = true;
      return;
    }
    const auto& ins = present(op.inputs(), "operator inputs");
    const auto& outs = present(op.outputs(), "operator outputs");
    if (outs.size() != 1 || ins.size() < 1) g_.fail(fmt::format("operator {}: unexpected inputs or outputs", index));
    const int out = outs.Get(0);
    tensor(out);
    for (const int in : ins)
      if (in >= 0) tensor(in);
    auto need_inputs = [&](flatbuffers::uoffset_t n) {
      if (ins.size() < n) g_.fail(fmt::format("operator {}: {} inputs, expected {}", index, ins.size(), n));
      for (flatbuffers::uoffset_t i = 0; i < n; ++i)
        if (ins.Get(i) < 0) g_.fail(fmt::format("operator {}: input {} missing", index, i));
    };
    xnn_status st = xnn_status_success;
    switch (code) {
      case kDequantize: {
        need_inputs(1);
        if (buffer_of(ins.Get(0)).empty()) g_.fail(fmt::format("operator {}: dequantize of a computed tensor", index));
        if (elements(shape_of(ins.Get(0))) != elements(shape_of(out))) g_.fail(fmt::format("operator {}: shapes differ", index));
        auto v = float_constant(ins.Get(0));
        g_.constants.push_back(std::move(v));
        dequantized_[out] = g_.constants.size() - 1;
        if (produced_[static_cast<size_t>(out)]) g_.fail(fmt::format("tensor {} is written twice", out));
        values_[static_cast<size_t>(out)] = define_value(out, g_.constants.back().data(), XNN_INVALID_VALUE_ID, 0);
        produced_[static_cast<size_t>(out)] = true;
        return;
      }
      case kConv2d:
      case kDepthwiseConv2d: {
        need_inputs(3);
        const int x = ins.Get(0), w = ins.Get(1), b = ins.Get(2);
        expect_rank(x, 4, index);
        expect_rank(w, 4, index);
        expect_rank(out, 4, index);
        const auto& xs = shape_of(x);
        const auto& ws = shape_of(w);
        const auto& os = shape_of(out);
        int stride_h, stride_w, dil_h, dil_w;
        fb::Padding padding;
        fb::ActivationFunctionType act;
        int multiplier = 1;
        if (code == kConv2d) {
          const auto* o = op.builtin_options_as_Conv2DOptions();
          if (!o) g_.fail(fmt::format("operator {}: no options", index));
          stride_h = o->stride_h(), stride_w = o->stride_w(), dil_h = o->dilation_h_factor(), dil_w = o->dilation_w_factor();
          padding = o->padding(), act = o->fused_activation_function();
        } else {
          const auto* o = op.builtin_options_as_DepthwiseConv2DOptions();
          if (!o) g_.fail(fmt::format("operator {}: no options", index));
          stride_h = o->stride_h(), stride_w = o->stride_w(), dil_h = o->dilation_h_factor(), dil_w = o->dilation_w_factor();
          padding = o->padding(), act = o->fused_activation_function(), multiplier = o->depth_multiplier();
        }
        for (const int s : {stride_h, stride_w, dil_h, dil_w, multiplier})
          if (s < 1 || s > 64) g_.fail(fmt::format("operator {}: stride, dilation or multiplier out of range", index));
        const int kh = ws[1], kw = ws[2];
        uint32_t pt = 0, pb = 0, pl = 0, pr = 0;
        if (padding == fb::Padding::SAME) {
          same_padding(xs[1], kh, stride_h, dil_h, pt, pb);
          same_padding(xs[2], kw, stride_w, dil_w, pl, pr);
        }
        const auto oh = (xs[1] + static_cast<int>(pt + pb) - ((kh - 1) * dil_h + 1)) / stride_h + 1;
        const auto ow = (xs[2] + static_cast<int>(pl + pr) - ((kw - 1) * dil_w + 1)) / stride_w + 1;
        if (oh != os[1] || ow != os[2] || xs[0] != os[0]) g_.fail(fmt::format("operator {}: output size does not follow", index));
        const Activation a = activation(act, index);
        const uint32_t xv = input_value(x), wv = input_value(w), bv = input_value(b);
        if (elements(shape_of(b)) != static_cast<std::size_t>(os[3])) g_.fail(fmt::format("operator {}: bias size", index));
        const uint32_t ov = output_value(out);
        if (code == kConv2d) {
          if (ws[0] != os[3] || ws[3] != xs[3]) g_.fail(fmt::format("operator {}: filter shape", index));
          st = xnn_define_convolution_2d(subgraph_, pt, pr, pb, pl, static_cast<uint32_t>(kh), static_cast<uint32_t>(kw),
                                         static_cast<uint32_t>(stride_h), static_cast<uint32_t>(stride_w),
                                         static_cast<uint32_t>(dil_h), static_cast<uint32_t>(dil_w), 1,
                                         static_cast<size_t>(xs[3]), static_cast<size_t>(os[3]), a.min, a.max, xv, wv,
                                         bv, ov, 0);
        } else {
          if (ws[0] != 1 || ws[3] != xs[3] * multiplier || os[3] != ws[3])
            g_.fail(fmt::format("operator {}: filter shape", index));
          st = xnn_define_depthwise_convolution_2d(subgraph_, pt, pr, pb, pl, static_cast<uint32_t>(kh),
                                                   static_cast<uint32_t>(kw), static_cast<uint32_t>(stride_h),
                                                   static_cast<uint32_t>(stride_w), static_cast<uint32_t>(dil_h),
                                                   static_cast<uint32_t>(dil_w), static_cast<uint32_t>(multiplier),
                                                   static_cast<size_t>(xs[3]), a.min, a.max, xv, wv, bv, ov, 0);
        }
        break;
      }
      case kAdd: {
        need_inputs(2);
        const auto* o = op.builtin_options_as_AddOptions();
        const Activation a = activation(o ? o->fused_activation_function() : fb::ActivationFunctionType::NONE, index);
        if (shape_of(ins.Get(0)) != shape_of(out) || shape_of(ins.Get(1)) != shape_of(out))
          g_.fail(fmt::format("operator {}: broadcasting add", index));
        const uint32_t a0 = input_value(ins.Get(0)), a1 = input_value(ins.Get(1));
        st = xnn_define_add2(subgraph_, a.min, a.max, a0, a1, output_value(out), 0);
        break;
      }
      case kPrelu: {
        need_inputs(2);
        const int x = ins.Get(0), slope = ins.Get(1);
        expect_rank(x, 4, index);
        const std::size_t c = static_cast<std::size_t>(shape_of(x)[3]);
        const auto dq = dequantized_.find(slope);
        if (elements(shape_of(slope)) != c || (buffer_of(slope).empty() && dq == dequantized_.end()) ||
            shape_of(out) != shape_of(x))
          g_.fail(fmt::format("operator {}: slope must be a per-channel constant", index));
        if (dq == dequantized_.end()) g_.constants.push_back(float_constant(slope));
        const float* slope_data = dq == dequantized_.end() ? g_.constants.back().data() : g_.constants[dq->second].data();
        const uint32_t sv = define_dims({c}, slope_data, XNN_INVALID_VALUE_ID, 0);
        const uint32_t xv = input_value(x);
        st = xnn_define_prelu(subgraph_, xv, sv, output_value(out), 0);
        break;
      }
      case kMaxPool2d:
      case kAveragePool2d: {
        need_inputs(1);
        const auto* o = op.builtin_options_as_Pool2DOptions();
        if (!o) g_.fail(fmt::format("operator {}: no options", index));
        const int x = ins.Get(0);
        expect_rank(x, 4, index);
        expect_rank(out, 4, index);
        const int fh = o->filter_height(), fw = o->filter_width(), sh = o->stride_h(), sw = o->stride_w();
        for (const int s : {fh, fw, sh, sw})
          if (s < 1 || s > 64) g_.fail(fmt::format("operator {}: pooling size out of range", index));
        uint32_t pt = 0, pb = 0, pl = 0, pr = 0;
        if (o->padding() == fb::Padding::SAME) {
          same_padding(shape_of(x)[1], fh, sh, 1, pt, pb);
          same_padding(shape_of(x)[2], fw, sw, 1, pl, pr);
        }
        const Activation a = activation(o->fused_activation_function(), index);
        const uint32_t xv = input_value(x);
        if (code == kMaxPool2d)
          st = xnn_define_max_pooling_2d(subgraph_, pt, pr, pb, pl, static_cast<uint32_t>(fh), static_cast<uint32_t>(fw),
                                         static_cast<uint32_t>(sh), static_cast<uint32_t>(sw), 1, 1, a.min, a.max, xv,
                                         output_value(out), 0);
        else
          st = xnn_define_average_pooling_2d(subgraph_, pt, pr, pb, pl, static_cast<uint32_t>(fh),
                                             static_cast<uint32_t>(fw), static_cast<uint32_t>(sh),
                                             static_cast<uint32_t>(sw), a.min, a.max, xv, output_value(out), 0);
        break;
      }
      case kPad: {
        need_inputs(2);
        const int x = ins.Get(0);
        const std::size_t rank = shape_of(x).size();
        if (shape_of(ins.Get(1)) != std::vector<int>{static_cast<int>(rank), 2} || rank != shape_of(out).size())
          g_.fail(fmt::format("operator {}: paddings shape", index));
        const auto p = int_constant(ins.Get(1), rank * 2);
        std::array<size_t, kMaxRank> pre{}, post{};
        for (std::size_t d = 0; d < rank; ++d) {
          if (p[2 * d] < 0 || p[2 * d + 1] < 0 || p[2 * d] > kMaxDim || p[2 * d + 1] > kMaxDim ||
              shape_of(x)[d] + p[2 * d] + p[2 * d + 1] != shape_of(out)[d])
            g_.fail(fmt::format("operator {}: paddings do not give the output shape", index));
          pre[d] = static_cast<size_t>(p[2 * d]);
          post[d] = static_cast<size_t>(p[2 * d + 1]);
        }
        const uint32_t xv = input_value(x);
        st = xnn_define_static_constant_pad(subgraph_, pre.data(), post.data(), 0.0f, xv, output_value(out), 0);
        break;
      }
      case kResizeBilinear: {
        need_inputs(2);
        const int x = ins.Get(0);
        expect_rank(x, 4, index);
        expect_rank(out, 4, index);
        const auto size = int_constant(ins.Get(1), 2);
        if (size[0] != shape_of(out)[1] || size[1] != shape_of(out)[2])
          g_.fail(fmt::format("operator {}: size does not match the output", index));
        const auto* o = op.builtin_options_as_ResizeBilinearOptions();
        uint32_t flags = XNN_FLAG_TENSORFLOW_LEGACY_MODE;
        if (o && o->align_corners()) flags = XNN_FLAG_ALIGN_CORNERS;
        else if (o && o->half_pixel_centers()) flags = 0;
        const uint32_t xv = input_value(x);
        st = xnn_define_static_resize_bilinear_2d(subgraph_, static_cast<size_t>(size[0]), static_cast<size_t>(size[1]),
                                                  xv, output_value(out), flags);
        break;
      }
      case kReshape: {
        need_inputs(1);
        const int x = ins.Get(0);
        if (elements(shape_of(x)) != elements(shape_of(out))) g_.fail(fmt::format("operator {}: reshape changes the size", index));
        std::vector<size_t> dims;
        for (const int d : shape_of(out)) dims.push_back(static_cast<size_t>(d));
        const uint32_t xv = input_value(x);
        st = xnn_define_static_reshape(subgraph_, dims.size(), dims.data(), xv, output_value(out), 0);
        break;
      }
      case kMean: {
        need_inputs(2);
        const int x = ins.Get(0);
        expect_rank(x, 4, index);
        const auto axes = int_constant(ins.Get(1), elements(shape_of(ins.Get(1))));
        if (!(axes.size() == 2 && std::min(axes[0], axes[1]) == 1 && std::max(axes[0], axes[1]) == 2))
          g_.fail(fmt::format("operator {}: MEAN over other axes than the spatial ones", index));
        const auto& xs = shape_of(x);
        if (elements(shape_of(out)) != static_cast<std::size_t>(xs[0] * xs[3]))
          g_.fail(fmt::format("operator {}: output size", index));
        const uint32_t xv = input_value(x);
        // XNNPACK's global pooling writes N x 1 x 1 x C; the model's N x C is the same memory.
        if (produced_[static_cast<size_t>(out)]) g_.fail(fmt::format("tensor {} is written twice", out));
        auto& ov = values_[static_cast<size_t>(out)];
        if (ov == kNoValue) {
          auto& dims = g_.xnn_dims.emplace_back(std::vector<size_t>{static_cast<size_t>(xs[0]), 1, 1, static_cast<size_t>(xs[3])});
          ov = define_dims(dims, nullptr, XNN_INVALID_VALUE_ID, 0);
        }
        produced_[static_cast<size_t>(out)] = true;
        const Activation a;
        st = xnn_define_global_average_pooling_2d(subgraph_, a.min, a.max, xv, ov, 0);
        break;
      }
      case kFullyConnected: {
        need_inputs(2);
        const int x = ins.Get(0), w = ins.Get(1);
        const auto* o = op.builtin_options_as_FullyConnectedOptions();
        const Activation a = activation(o ? o->fused_activation_function() : fb::ActivationFunctionType::NONE, index);
        expect_rank(w, 2, index);
        const auto& ws = shape_of(w);
        if (shape_of(x).empty() || shape_of(x).back() != ws[1] || shape_of(out).empty() || shape_of(out).back() != ws[0])
          g_.fail(fmt::format("operator {}: weights shape", index));
        const uint32_t xv = input_value(x), wv = input_value(w);
        uint32_t bv = kNoValue;
        if (ins.size() > 2 && ins.Get(2) >= 0) {
          if (elements(shape_of(ins.Get(2))) != static_cast<std::size_t>(ws[0])) g_.fail(fmt::format("operator {}: bias size", index));
          bv = input_value(ins.Get(2));
        }
        st = xnn_define_fully_connected(subgraph_, a.min, a.max, xv, wv, bv, output_value(out), 0);
        break;
      }
      case kLogistic: {
        need_inputs(1);
        if (elements(shape_of(ins.Get(0))) != elements(shape_of(out))) g_.fail(fmt::format("operator {}: shapes differ", index));
        const uint32_t xv = input_value(ins.Get(0));
        st = xnn_define_sigmoid(subgraph_, xv, output_value(out), 0);
        break;
      }
      default:
        g_.fail(fmt::format("operator {}: unsupported builtin operator {}", index, code));
    }
    if (st != xnn_status_success) g_.fail(fmt::format("operator {} (builtin {}): XNNPACK refused its parameters", index, code));
  }

  void bind() {
    for (const auto& in : g_.inputs) g_.input_buffers.emplace_back(in.elements + kExtraFloats, 0.0f);
    for (const auto& out : g_.outputs) g_.output_buffers.emplace_back(out.elements + kExtraFloats, 0.0f);
    std::vector<xnn_external_value> ext;
    for (const auto& [t, id] : external_of_) {
      const auto it = placement_.find(t);
      float* p = nullptr;
      if (it == placement_.end()) {
        const auto& inputs = graph_inputs();
        const auto pos = std::find(inputs.begin(), inputs.end(), t) - inputs.begin();
        p = g_.input_buffers[static_cast<size_t>(pos)].data();
      } else {
        p = g_.output_buffers[static_cast<size_t>(it->second.output)].data() + it->second.offset;
      }
      ext.push_back({id, p});
    }
    if (xnn_setup_runtime(g_.runtime, ext.size(), ext.data()) != xnn_status_success)
      g_.fail("XNNPACK could not bind the inputs and outputs");
  }

  TfliteGraph::Impl& g_;
  const fb::Model& model_;
  const fb::SubGraph* sg_ = nullptr;
  xnn_subgraph_t subgraph_ = nullptr;
  std::vector<uint32_t> values_;
  std::vector<std::vector<int>> shapes_;
  std::vector<bool> produced_;
  std::vector<size_t> pending_outputs_;
  std::map<int, uint32_t> external_of_;
  std::map<int, Placement> placement_;
  std::map<int, std::size_t> dequantized_;  // DEQUANTIZE output -> its index in g_.constants
  std::vector<int> laid_ops_;
  uint32_t next_external_ = 0;
};

}  // namespace

TfliteGraph::TfliteGraph() = default;
TfliteGraph::~TfliteGraph() = default;
TfliteGraph::TfliteGraph(TfliteGraph&&) noexcept = default;
TfliteGraph& TfliteGraph::operator=(TfliteGraph&&) noexcept = default;

void TfliteGraph::load(std::span<const uint8_t> model, std::string_view name) {
  auto impl = std::make_unique<Impl>();
  impl->name = std::string(name);
  if (model.size() < 8 || !fb::ModelBufferHasIdentifier(model.data())) impl->fail("not a TensorFlow Lite model");
  flatbuffers::Verifier verifier(model.data(), model.size(), 64, 1u << 22);
  if (!fb::VerifyModelBuffer(verifier)) impl->fail("damaged TensorFlow Lite model (FlatBuffer verification failed)");
  ensure_xnnpack();
  Builder(*impl, *fb::GetModel(model.data())).build();
  impl_ = std::move(impl);
}

bool TfliteGraph::loaded() const noexcept { return impl_ != nullptr; }
int TfliteGraph::input_count() const noexcept { return impl_ ? static_cast<int>(impl_->inputs.size()) : 0; }
int TfliteGraph::output_count() const noexcept { return impl_ ? static_cast<int>(impl_->outputs.size()) : 0; }
const TensorInfo& TfliteGraph::input_info(int i) const noexcept { return impl_->inputs[static_cast<size_t>(i)]; }
const TensorInfo& TfliteGraph::output_info(int i) const noexcept { return impl_->outputs[static_cast<size_t>(i)]; }

int TfliteGraph::find_output(std::string_view name) const noexcept {
  if (!impl_) return -1;
  for (std::size_t i = 0; i < impl_->outputs.size(); ++i)
    if (impl_->outputs[i].name == name) return static_cast<int>(i);
  return -1;
}

float* TfliteGraph::input(int i) noexcept { return impl_->input_buffers[static_cast<size_t>(i)].data(); }
const float* TfliteGraph::output(int i) const noexcept { return impl_->output_buffers[static_cast<size_t>(i)].data(); }

bool TfliteGraph::run() noexcept { return impl_ && xnn_invoke_runtime(impl_->runtime) == xnn_status_success; }

std::vector<uint8_t> read_model_file(const std::string& path, std::size_t max_bytes) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw InputError(fmt::format("{}: cannot open the model file", path));
  const auto size = f.tellg();
  if (size < 0) throw InputError(fmt::format("{}: cannot read the model file", path));
  if (static_cast<std::size_t>(size) > max_bytes) throw InputError(fmt::format("{}: model file larger than {} bytes", path, max_bytes));
  std::vector<uint8_t> bytes(static_cast<std::size_t>(size));
  f.seekg(0);
  if (!f.read(reinterpret_cast<char*>(bytes.data()), size)) throw InputError(fmt::format("{}: cannot read the model file", path));
  return bytes;
}

}  // namespace handcap::nn
