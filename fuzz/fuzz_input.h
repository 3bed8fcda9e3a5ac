// What the fuzz targets share: the input as a file, for readers that only take a path.
//
// A target calls the real reader on the fuzzer's bytes. A Status error is the reader
// doing its job; a crash, a sanitizer report, an exception that escapes the reader (they
// promise never to throw), a hang or a leak is a finding (libFuzzer stops and writes the
// input as crash-*/timeout-*/leak-*).
#pragma once

#include <stdlib.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace ocelli::fuzz {

// A private folder for this process (removed at exit), so fuzzers run side by side
// (-jobs, -fork) never share a file.
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/ocelli-fuzz-XXXXXX";
    if (!mkdtemp(pattern.data())) {
      std::perror("ocelli fuzz: mkdtemp");
      std::abort();
    }
    static std::string keep = pattern;
    std::atexit([] {
      const std::string cmd = "rm -rf '" + keep + "'";
      if (std::system(cmd.c_str()) != 0)
        std::fprintf(stderr, "ocelli fuzz: could not remove %s\n", keep.c_str());
    });
    return pattern;
  }();
  return dir;
}

// Writes `bytes` to ScratchDir()/name (replacing the last input) and returns its path.
inline std::string WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  const std::string path = ScratchDir() + "/" + name;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
    std::perror(("ocelli fuzz: write " + path).c_str());
    std::abort();
  }
  return path;
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace ocelli::fuzz
