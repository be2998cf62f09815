// Error classes that cross the app boundary, each mapped to one exit code
// (README, "Exit codes"). Thrown at start-up only; the hot path returns statuses.
#pragma once

#include <stdexcept>
#include <string>

namespace handcap {

// A file or input stream that is missing or malformed. Exit code 3.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A camera or capture device that is missing or failed. Exit code 4.
class DeviceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An output that cannot be written (no such folder, disk full). Exit code 5.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace exit_code {
inline constexpr int kOk = 0;
inline constexpr int kFailure = 1;     // unexpected internal error
inline constexpr int kUsage = 2;       // bad command line
inline constexpr int kInput = 3;       // InputError
inline constexpr int kDevice = 4;      // DeviceError
inline constexpr int kOutput = 5;      // OutputError
inline constexpr int kInterrupted = 130;  // stopped by SIGINT or SIGTERM after flushing
}  // namespace exit_code

}  // namespace handcap
