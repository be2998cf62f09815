// Output files that a failed or killed run cannot destroy. A regular (or not
// yet existing) target is written under a temporary name beside it and
// renamed onto it by commit(); until then the old file stays whole, and a run
// that ends without commit() - an error, an exception, a second SIGINT -
// removes the temporary file (on a second signal the signal handler does,
// platform/terminal/signals.hpp). A lock beside the target refuses a second
// writer of the same output instead of interleaving the two.
//
// kInPlace writes the target itself (for a file that another program follows
// while a camera runs); so does any target that is not a regular file (a
// FIFO, a character device such as /dev/full): there is nothing to keep.
#pragma once

#include <cstdio>
#include <functional>
#include <string>

#include <sys/types.h>

namespace handcap::platform {

class OutputFile {
 public:
  enum class Mode { kReplace, kInPlace };

  OutputFile() = default;
  ~OutputFile();  // discard() unless committed
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  // Takes the target's lock and chooses the path to write. Creates nothing
  // but the lock file (".NAME.lock" beside the target, removed again by
  // commit() and discard()). Throws OutputError: "est.csv: another run is
  // writing it", "est.csv: cannot create a file in its folder: ...".
  void prepare(const std::string& target, Mode mode);
  // The path to open for writing: the temporary file, or the target in place.
  const std::string& write_path() const noexcept { return write_path_; }
  const std::string& target() const noexcept { return target_; }
  bool in_place() const noexcept { return write_path_ == target_; }

  // Renames the temporary file onto the target (with the old target's
  // permissions) and releases the lock. False, with errno kept in
  // error_number(), when the rename failed; the temporary file is then removed.
  bool commit() noexcept;
  // Removes the temporary file (the target stays as it was) and releases the lock.
  void discard() noexcept;
  int error_number() const noexcept { return errno_; }

 private:
  // Removes the temporary file when asked, then forgets it and the lock.
  void finish(bool remove_temporary) noexcept;
  void release_lock() noexcept;

  std::string target_, write_path_, lock_path_;
  int lock_fd_ = -1;
  mode_t old_mode_ = 0;
  bool had_target_ = false;
  bool registered_ = false;
  int errno_ = 0;
};

// Writes a whole file through an OutputFile (kReplace; "-": stdout):
// `fill` writes the content to the stream it is given and returns false when
// a write failed. The target is replaced only when every write, the flush and
// the close succeeded; otherwise it stays as it was. Throws OutputError
// ("motion.bvh: write failed: No space left on device").
void write_output_file(const std::string& target, const std::function<bool(std::FILE*)>& fill);

// True when `a` and `b` name the same file: the same device and inode when
// both exist, else the same absolute path after resolving symbolic links of
// the existing part. "-" (stdout) is never the same as a file.
bool same_file(const std::string& a, const std::string& b);

}  // namespace handcap::platform
