#pragma once
/// \file length_unit.h
/// Length units as files name them (ImageJ, OME-XML, VDB metadata): nm, um and its micro
/// signs and escapes, mm, cm, m, Angstrom, pm, inch.
#include <string>

namespace myomesh {

/// Nanometres per \p unit (case and surrounding blanks ignored), or 0 for "pixel", an
/// empty and an unknown unit.
double lengthUnitToNm(std::string unit);

} // namespace myomesh
