#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include <sys/stat.h>

#include "engine/io/format_error.hpp"

namespace handcap {

std::string read_text_file(const std::string& path, size_t max_bytes) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw FormatError(path, "", std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw FormatError(path, "", "is a directory, not a file");
  if (static_cast<unsigned long long>(st.st_size) > max_bytes)
    throw FormatError(path, "", "file too large (" + std::to_string(st.st_size) + " bytes, limit " +
                                    std::to_string(max_bytes) + ")");
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw FormatError(path, "", std::strerror(errno));
  std::string text;
  char buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f.get())) > 0) {
    text.append(buf, n);
    if (text.size() > max_bytes) throw FormatError(path, "", "file too large");
  }
  if (std::ferror(f.get())) throw FormatError(path, "", "read error");
  return text;
}

}  // namespace handcap
