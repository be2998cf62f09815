// Typed, validated access to nlohmann::json fields for the format readers:
// each failure names the field path and the reason (see format_error.hpp).
#pragma once

#include <cmath>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "engine/io/format_error.hpp"

namespace handcap::json_fields {

class Reader {
 public:
  explicit Reader(std::string_view source) : source_(source) {}

  [[noreturn]] void fail(const std::string& path, std::string_view reason) const {
    throw FormatError(source_, path, reason);
  }

  nlohmann::json parse(std::string_view text) const;

  const nlohmann::json& member(const nlohmann::json& obj, const std::string& path, const char* key) const {
    if (!obj.is_object()) fail(path, "must be an object");
    auto it = obj.find(key);
    if (it == obj.end()) fail(join(path, key), "missing");
    return *it;
  }
  const nlohmann::json* optional_member(const nlohmann::json& obj, const std::string& path,
                                        const char* key) const {
    if (!obj.is_object()) fail(path, "must be an object");
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }
  double number(const nlohmann::json& v, const std::string& path, double lo, double hi) const {
    if (!v.is_number()) fail(path, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(path, "must be finite");
    if (x < lo || x > hi) fail(path, "out of range [" + fmt(lo) + ", " + fmt(hi) + "]");
    return x;
  }
  long long integer(const nlohmann::json& v, const std::string& path, long long lo, long long hi) const {
    if (!v.is_number_integer()) fail(path, "must be an integer");
    const long long x = v.get<long long>();
    if (x < lo || x > hi) fail(path, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return x;
  }
  std::string string(const nlohmann::json& v, const std::string& path) const {
    if (!v.is_string()) fail(path, "must be a string");
    return v.get<std::string>();
  }
  const nlohmann::json& array(const nlohmann::json& v, const std::string& path, size_t min_size,
                              size_t max_size) const {
    if (!v.is_array()) fail(path, "must be an array");
    if (v.size() < min_size || v.size() > max_size)
      fail(path, min_size == max_size ? "must have " + std::to_string(min_size) + " elements"
                                      : "must have " + std::to_string(min_size) + " to " +
                                            std::to_string(max_size) + " elements");
    return v;
  }

  static std::string join(const std::string& path, std::string_view key) {
    return path.empty() ? std::string(key) : path + "." + std::string(key);
  }
  static std::string index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

 private:
  static std::string fmt(double x) {
    std::string s = std::to_string(x);
    while (s.size() > 1 && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s;
  }
  std::string source_;
};

}  // namespace handcap::json_fields
