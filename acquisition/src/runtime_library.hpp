// A C library opened at run time by its soname, for a dependency that only
// some commands need: linked, it would cost every command its loading at
// start-up (mat.cpp and sound_library.cpp give the figures). Internal.
#pragma once

#include <dlfcn.h>

#include <string>

namespace bcg::acquisition::detail {

class RuntimeLibrary {
 public:
  /// Opens `soname`; it stays open for the life of the process.
  explicit RuntimeLibrary(const char* soname) : soname_(soname) {
    handle_ = ::dlopen(soname, RTLD_NOW | RTLD_LOCAL);
    if (!handle_) {
      const char* why = ::dlerror();
      failure_ = why ? why : soname_ + " cannot be opened";
    }
  }

  /// Points `function` at the library's symbol `name`; the first one missing
  /// becomes the failure.
  template <typename Function>
  void find(Function*& function, const char* name) {
    function = handle_ ? reinterpret_cast<Function*>(::dlsym(handle_, name)) : nullptr;
    if (!function && failure_.empty()) failure_ = soname_ + " has no " + name;
  }

  /// Why the library or one of its functions could not be had; empty when all were.
  const std::string& failure() const { return failure_; }

 private:
  std::string soname_;
  void* handle_ = nullptr;
  std::string failure_;
};

}  // namespace bcg::acquisition::detail
