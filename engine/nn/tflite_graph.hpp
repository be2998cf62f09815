// A float TensorFlow Lite model run on the CPU by XNNPACK.
//
// load() reads the model's FlatBuffer (engine/nn/tflite_subset.fbs), checks
// every index, shape and buffer against each other, turns the fp16 weights
// of DEQUANTIZE operators into fp32 constants, and builds one XNNPACK
// runtime for the whole graph, with the input and output buffers owned here
// and bound once. run() is then one invocation: no allocation, no
// exceptions, single-threaded (the caller chooses the thread; results do not
// depend on it).
//
// Operators: CONV_2D, DEPTHWISE_CONV_2D, ADD, PRELU, MAX_POOL_2D,
// AVERAGE_POOL_2D, PAD, RESIZE_BILINEAR, RESHAPE, MEAN over the two spatial
// axes, FULLY_CONNECTED, LOGISTIC, DEQUANTIZE of constants, fused RELU /
// RELU6 / RELU_N1_TO_1, and CONCATENATION where it only lays graph outputs
// side by side (every dimension before the axis is 1): its inputs are then
// written straight into their places in the output buffer. Anything else is
// refused at load with the operator named.
//
// Ownership: the graph keeps copies of every constant it uses; the model
// bytes are only read during load().
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace handcap::nn {

struct TensorInfo {
  std::string name;
  std::vector<int> shape;  // as in the model (NHWC for images)
  std::size_t elements = 0;
};

class TfliteGraph {
 public:
  TfliteGraph();
  ~TfliteGraph();
  TfliteGraph(TfliteGraph&&) noexcept;
  TfliteGraph& operator=(TfliteGraph&&) noexcept;
  TfliteGraph(const TfliteGraph&) = delete;
  TfliteGraph& operator=(const TfliteGraph&) = delete;

  // Builds the runtime. Throws InputError "NAME: reason" for a file that is
  // not a valid float TFLite model of the supported operators, and
  // std::runtime_error when XNNPACK cannot be initialised on this CPU.
  void load(std::span<const uint8_t> model, std::string_view name);
  bool loaded() const noexcept;

  int input_count() const noexcept;
  int output_count() const noexcept;
  const TensorInfo& input_info(int i) const noexcept;
  const TensorInfo& output_info(int i) const noexcept;
  // Index of the output named `name`, or -1.
  int find_output(std::string_view name) const noexcept;

  // The input buffers (input_info(i).elements floats), filled by the caller
  // before run(), and the outputs, valid after it until the next run().
  float* input(int i) noexcept;
  const float* output(int i) const noexcept;

  // One inference. False only when XNNPACK reports a failure.
  bool run() noexcept;

  struct Impl;  // internal (tflite_graph.cpp)

 private:
  std::unique_ptr<Impl> impl_;
};

// The model file's bytes (at most `max_bytes`); throws InputError naming the
// file when it is missing, unreadable or larger.
std::vector<uint8_t> read_model_file(const std::string& path, std::size_t max_bytes = std::size_t{64} << 20);

}  // namespace handcap::nn
