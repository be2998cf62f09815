// Helpers shared by the unit tests: temporary folders, the built program.
#pragma once

#include <string>

namespace handcap::test {

// A fresh folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

void write_file(const std::string& path, const std::string& text);
std::string read_file(const std::string& path);

// Runs the handcap binary with arguments (shell-quoted by the caller); returns
// the exit status and fills stdout/stderr when the pointers are non-null.
int run_handcap(const std::string& args, std::string* out = nullptr, std::string* err = nullptr);

}  // namespace handcap::test
