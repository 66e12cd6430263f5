#include "io/length_unit.h"

#include <cctype>

namespace myomesh {

namespace {

std::string trimmed(const std::string& s)
{
    std::size_t a = 0, b = s.size();
    while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
    while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
    return s.substr(a, b - a);
}

void replaceAll(std::string& s, const std::string& from, const std::string& to)
{
    for (std::size_t p = 0; (p = s.find(from, p)) != std::string::npos; p += to.size()) s.replace(p, from.size(), to);
}

} // namespace

double lengthUnitToNm(std::string unit)
{
    unit = trimmed(unit);
    // Escapes ImageJ/tifffile (\u00B5) and XML (&#181;) use for micro and angstrom signs.
    for (const char* micro : {"\\u00B5", "\\u00b5", "\\u03BC", "\\u03bc", "&#181;", "&#xB5;", "&#xb5;", "&#956;",
                              "&micro;", "\xCE\xBC" /* greek mu */})
        replaceAll(unit, micro, "\xC2\xB5");
    for (const char* ang : {"\\u00C5", "\\u00c5", "\\u212B", "\\u212b", "&#197;", "&#xC5;", "&#xc5;", "&#8491;",
                            "\xE2\x84\xAB" /* angstrom sign */, "\xC3\xA5" /* small a ring */})
        replaceAll(unit, ang, "\xC3\x85");
    std::string u;
    for (char c : unit) u += char(std::tolower(static_cast<unsigned char>(c)));
    if (u == "nm" || u == "nanometer" || u == "nanometers" || u == "nanometre" || u == "nanometres") return 1.0;
    if (u == "um" || u == "\xC2\xB5m" || u == "micron" || u == "microns" || u == "micrometer" ||
        u == "micrometers" || u == "micrometre" || u == "micrometres")
        return 1e3;
    if (u == "mm" || u == "millimeter" || u == "millimeters" || u == "millimetre" || u == "millimetres") return 1e6;
    if (u == "cm" || u == "centimeter" || u == "centimeters" || u == "centimetre" || u == "centimetres") return 1e7;
    if (u == "m" || u == "meter" || u == "meters" || u == "metre" || u == "metres") return 1e9;
    if (u == "a" || u == "\xC3\x85" || u == "angstrom" || u == "angstroms" || u == "\xC3\x85ngstr\xC3\xB6m") return 0.1;
    if (u == "pm" || u == "picometer" || u == "picometers" || u == "picometre" || u == "picometres") return 1e-3;
    if (u == "inch" || u == "inches" || u == "in") return 2.54e7;
    return 0.0; // pixel, none, unknown
}

} // namespace myomesh
