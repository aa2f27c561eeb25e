#pragma once
// Text put into XML or HTML markup (the QGIS style documents, the HTML report): the five
// characters that could end a text node or an attribute value, escaped. &#39; rather than
// &apos;, which HTML 4 lacks; both are XML.
#include <string>
#include <string_view>

namespace urbandict {

inline std::string markup_escaped(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace urbandict
