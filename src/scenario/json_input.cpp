// JSON input with limits (include/slung/json_input.hpp).
#include <slung/json_input.hpp>
#include <slung/scenario.hpp>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <vector>

namespace slung {
namespace {

using json = nlohmann::json;

[[noreturn]] void fail(const std::string& source, const std::string& path, const std::string& msg) {
  throw InputError::in(source, path, msg);
}

// The parser's callback sees every key and value before nlohmann builds
// deeper: it rejects duplicate keys (nlohmann would keep the last one
// silently), NUL in keys and strings (it cuts paths and messages) and
// nesting deeper than kMaxJsonDepth (nlohmann's dump, copy and merge_patch
// recurse), each with the JSON path.
json::parser_callback_t guard(const std::string& source) {
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;
    std::size_t index = 0;
  };
  auto stack = std::make_shared<std::vector<Frame>>();
  return [stack, source](int, json::parse_event_t ev, json& parsed) {
    auto& st = *stack;
    auto path = [&] {
      std::string p;
      for (const Frame& g : st) p += (p.empty() ? "" : ".") + (g.object ? g.key : std::to_string(g.index));
      return shorten(p, 160);
    };
    auto element_done = [&] {
      if (!st.empty() && !st.back().object) ++st.back().index;
    };
    auto open = [&](bool object) {
      if (st.size() >= static_cast<std::size_t>(kMaxJsonDepth))
        fail(source, path(), "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels, the limit");
      st.push_back({object, {}, {}, 0});
    };
    using E = json::parse_event_t;
    switch (ev) {
      case E::object_start: open(true); break;
      case E::array_start: open(false); break;
      case E::object_end:
      case E::array_end:
        st.pop_back();
        element_done();
        break;
      case E::value:
        if (parsed.is_string() && parsed.get_ref<const std::string&>().find('\0') != std::string::npos)
          fail(source, path(), "a string must not contain NUL (\\u0000)");
        element_done();
        break;
      case E::key: {
        Frame& f = st.back();
        f.key = parsed.get<std::string>();
        if (f.key.find('\0') != std::string::npos) {
          // Shown escaped: a message is cut at a NUL.
          for (std::size_t k; (k = f.key.find('\0')) != std::string::npos;) f.key.replace(k, 1, "\\u0000");
          fail(source, path(), "a key must not contain NUL (\\u0000)");
        }
        if (!f.keys.insert(f.key).second) fail(source, path(), "duplicate key (JSON would keep only the last one)");
        break;
      }
    }
    return true;
  };
}

// Finds where the parser stopped, for errors whose exception carries no
// position (a number overflow).
struct Locator : json::json_sax_t {
  std::size_t position = 0;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t pos, const std::string&, const nlohmann::detail::exception&) override {
    position = pos;
    return false;
  }
};

// "file:line:col: malformed JSON: what", `byte` counting the bytes read, the
// last one being the offending one; nlohmann's "[json.exception…] … column N: " dropped.
[[noreturn]] void malformed(const std::string& source, const std::string& text, std::size_t byte, std::string what) {
  const std::size_t pos = std::min<std::size_t>(byte > 0 ? byte - 1 : 0, text.size());
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + pos, '\n'));
  const std::size_t nl = pos == 0 ? std::string::npos : text.rfind('\n', pos - 1);
  const std::size_t col = nl == std::string::npos ? pos + 1 : pos - nl;
  const auto c = what.find("column");
  const auto colon = c == std::string::npos ? std::string::npos : what.find(": ", c);
  if (colon != std::string::npos) what = what.substr(colon + 2);
  else if (const auto b = what.find("] "); what.rfind("[json.exception", 0) == 0 && b != std::string::npos)
    what = what.substr(b + 2);
  throw InputError("", source + ":" + std::to_string(line) + ":" + std::to_string(col) + ": malformed JSON: " +
                           shorten(what, 160), InputError::Verbatim{});
}

}  // namespace

std::string shorten_long_words(const std::string& message, std::size_t max_word) {
  const auto space = [](char c) { return c == ' ' || c == '\n' || c == '\t' || c == '\r'; };
  const auto boundary = [&](std::size_t k) {  // back to the start of a UTF-8 sequence
    while (k > 0 && (static_cast<unsigned char>(message[k]) & 0xC0) == 0x80) --k;
    return k;
  };
  const std::size_t keep_head = max_word / 2, keep_tail = max_word / 4;
  std::string out;
  std::size_t i = 0;
  while (i < message.size()) {
    std::size_t j = i;
    while (j < message.size() && !space(message[j])) ++j;
    if (j - i > max_word) {
      const std::size_t head_end = boundary(i + keep_head), tail_start = boundary(j - keep_tail);
      out.append(message, i, head_end - i);
      std::size_t chars = 0;  // UTF-8 characters, not bytes
      for (std::size_t k = i; k < j; ++k) chars += (static_cast<unsigned char>(message[k]) & 0xC0) != 0x80;
      out += "…(" + std::to_string(chars) + " characters)…";
      out.append(message, tail_start, j - tail_start);
    } else {
      out.append(message, i, j - i);
    }
    while (j < message.size() && space(message[j])) out += message[j++];
    i = j;
  }
  return out;
}

std::string shorten(std::string_view s, std::size_t max) {
  if (s.size() <= max) return std::string(s);
  std::size_t k = max;
  while (k > 0 && (static_cast<unsigned char>(s[k]) & 0xC0) == 0x80) --k;  // not inside a UTF-8 sequence
  return std::string(s.substr(0, k)) + "…";
}

json parse_json_text(const std::string& text, const std::string& source) {
  try {
    return json::parse(text, guard(source));
  } catch (const json::parse_error& e) {
    malformed(source, text, e.byte, e.what());
  } catch (const json::out_of_range& e) {  // 406: a number beyond a double's range
    Locator where;
    json::sax_parse(text, &where);
    malformed(source, text, where.position, std::string(e.what()) + " (beyond the range of a double)");
  }
}

json read_json_file(const std::string& path, const std::string& what) {
  namespace fs = std::filesystem;
  auto refuse = [&](const std::string& why) {
    throw InputError("", path + ": cannot read " + what + ": " + why, InputError::Verbatim{});
  };
  const std::string limit = "the limit for JSON input is " + std::to_string(kMaxJsonFileBytes >> 20) + " MiB";
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) refuse(ec ? ec.message() : "no such file");
  if (fs::is_directory(st)) refuse("it is a directory, not a JSON file");
  // Devices, pipes and sockets can be endless (/dev/zero).
  if (!fs::is_regular_file(st)) refuse("not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) refuse(std::strerror(errno));
  std::string text;
  std::vector<char> buf(std::size_t(1) << 16);
  // Read in blocks, not by the size reported: /proc files say 0, and a file may grow.
  while (in.read(buf.data(), static_cast<std::streamsize>(buf.size())) || in.gcount() > 0) {
    text.append(buf.data(), static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxJsonFileBytes) refuse("larger than " + std::to_string(kMaxJsonFileBytes) + " bytes; " + limit);
  }
  if (in.bad()) refuse("read error");
  return parse_json_text(text, path);
}

InputError InputError::in(const std::string& source, std::string path, const std::string& message,
                          std::size_t max_path) {
  const std::string shown = max_path > 0 ? shorten(path, max_path) : path;
  InputError e(path, source + ": " + (path.empty() ? message : "`" + shown + "`: " + message), Verbatim{});
  e.source_ = source;
  return e;
}

}  // namespace slung
