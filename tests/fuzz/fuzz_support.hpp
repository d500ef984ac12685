#pragma once
// Shared by the fuzz targets: the rule each one enforces (a reader may answer bad input only
// with the exception types it documents) and a private folder for readers that take a path.

#include <stdlib.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <typeinfo>

#include "core/common/error.hpp"

namespace handey::fuzz {

/// Reports a finding and aborts, so that libFuzzer keeps the input as a crash artifact.
[[noreturn]] inline void fail(const char* where, const std::string& message) {
  std::fprintf(stderr, "\n==handey-fuzz== finding in %s: %s\n", where, message.c_str());
  std::fflush(stderr);
  std::abort();
}

/// Runs `read` and returns true when it returned normally, false on an InputError (the
/// documented answer to bad input). Any other exception leaving it is a finding.
template <class Read>
bool readsOrRefuses(const char* where, Read&& read) {
  try {
    read();
    return true;
  } catch (const InputError&) {
    return false;
  } catch (const std::exception& e) {
    fail(where, std::string("undocumented exception ") + typeid(e).name() + ": " + e.what());
  } catch (...) {
    fail(where, "an exception that is not a std::exception");
  }
}

/// Runs `step`, which must not throw at all (writing back what was read, for instance).
template <class Step>
void mustSucceed(const char* where, Step&& step) {
  try {
    step();
  } catch (const std::exception& e) {
    fail(where, std::string(typeid(e).name()) + ": " + e.what());
  }
}

/// A fresh folder under $TMPDIR (or /tmp) for this process, removed when it exits normally.
inline const std::filesystem::path& tempDir() {
  struct Dir {
    std::filesystem::path path;
    Dir() {
      std::string pattern =
          (std::filesystem::temp_directory_path() / "handey-fuzz-XXXXXX").string();
      if (::mkdtemp(pattern.data()) == nullptr) fail("tempDir", "mkdtemp failed for " + pattern);
      path = pattern;
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Dir dir;
  return dir.path;
}

/// Writes the bytes to `name` in tempDir() and returns the file's path.
inline std::string writeTemp(const std::string& name, const uint8_t* data, std::size_t size) {
  const std::string path = (tempDir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) fail("writeTemp", "cannot write " + path);
  return path;
}

inline std::string writeTemp(const std::string& name, const std::string& text) {
  return writeTemp(name, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

inline std::string asText(const uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace handey::fuzz
