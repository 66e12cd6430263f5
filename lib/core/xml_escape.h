#pragma once
/// \file xml_escape.h
/// Text made safe for XML and SVG element content and attribute values.
#include <string>

namespace myomesh {

/// \p s with &, <, > and " replaced by their entities.
inline std::string xmlEscape(const std::string& s)
{
    std::string out;
    out.reserve(s.size());
    for (char c : s) {
        switch (c) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        default: out += c;
        }
    }
    return out;
}

} // namespace myomesh
