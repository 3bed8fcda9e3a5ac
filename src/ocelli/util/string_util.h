#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace ocelli {

// Splits on `sep`, keeping empty fields (CSV-style).
std::vector<std::string> Split(std::string_view text, char sep);
std::string Trim(std::string_view text);
bool StartsWith(std::string_view text, std::string_view prefix);
// Reads a whole file; returns false and leaves `out` empty on failure.
bool ReadTextFile(const std::string& path, std::string* out);

}  // namespace ocelli
