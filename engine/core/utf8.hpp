#pragma once
// UTF-8 for the text that leaves the engine: the C ABI promises UTF-8 strings, and an error
// message may quote bytes of an input that are not (JSON's parser quotes what it last read).
#include <cstdint>
#include <string>
#include <string_view>

namespace urbandict {

// The length of the well-formed UTF-8 sequence starting at text[i], or 0 if none starts there
// (a stray continuation byte, a truncated sequence, an overlong form, a surrogate, > U+10FFFF).
inline std::size_t utf8_sequence_length(std::string_view text, std::size_t i) {
  const auto lead = static_cast<unsigned char>(text[i]);
  std::size_t length = 0;
  std::uint32_t code = 0;
  if (lead < 0x80) return 1;
  if ((lead & 0xE0) == 0xC0) { length = 2; code = lead & 0x1Fu; }
  else if ((lead & 0xF0) == 0xE0) { length = 3; code = lead & 0x0Fu; }
  else if ((lead & 0xF8) == 0xF0) { length = 4; code = lead & 0x07u; }
  else return 0;
  if (i + length > text.size()) return 0;
  for (std::size_t k = 1; k < length; ++k) {
    const auto next = static_cast<unsigned char>(text[i + k]);
    if ((next & 0xC0) != 0x80) return 0;
    code = (code << 6) | (next & 0x3Fu);
  }
  static constexpr std::uint32_t smallest[] = {0, 0, 0x80, 0x800, 0x10000};
  if (code < smallest[length] || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) return 0;
  return length;
}

inline bool is_utf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = utf8_sequence_length(text, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

// The text with each byte that starts no well-formed sequence replaced by U+FFFD.
inline std::string as_utf8(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = utf8_sequence_length(text, i);
    if (n == 0) {
      out += "\xEF\xBF\xBD";
      ++i;
    } else {
      out.append(text.substr(i, n));
      i += n;
    }
  }
  return out;
}

}  // namespace urbandict
