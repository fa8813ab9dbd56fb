#pragma once
/// \file json_input.hpp
/// Reading JSON input (specs, scenarios, stored specs) with the limits that
/// keep hostile input a clear InputError (docs/DECISIONS.md "Sweep spec"):
/// regular files only, at most kMaxJsonFileBytes, nesting at most
/// kMaxJsonDepth, no duplicate keys, no NUL in keys or strings, and numbers
/// that fit a double. Every message starts with the source name.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <string_view>

namespace slung {

constexpr std::size_t kMaxJsonFileBytes = std::size_t(16) << 20;  ///< 16 MiB
/// Scenarios nest 4 levels and specs 7; 64 leaves room and keeps nlohmann's
/// recursive dump, copy and merge_patch far from the stack's end.
constexpr int kMaxJsonDepth = 64;

/// Parses `text`; `source` (a file name) starts every message, with
/// line:column where the parser knows it. Throws InputError.
nlohmann::json parse_json_text(const std::string& text, const std::string& source);

/// Reads and parses the regular file `path` (`what` names it in messages,
/// e.g. "the sweep spec"). Throws InputError.
nlohmann::json read_json_file(const std::string& path, const std::string& what);

/// `s` cut to `max` bytes (at a UTF-8 boundary) with "…" appended, for
/// echoing user text in messages.
std::string shorten(std::string_view s, std::size_t max = 80);

/// `message` with each run of more than `max_word` bytes without white
/// space (a 5,000-character path, a long value) cut to its first and last
/// bytes around "…(N characters)…", at UTF-8 boundaries: what every error
/// message of the tool goes through before it is printed.
std::string shorten_long_words(const std::string& message, std::size_t max_word = 240);

}  // namespace slung
