#pragma once
// Small text helpers shared by the readers of csv, TUM and option strings.
#include <string>

namespace tptio {

/// s without leading and trailing whitespace (space, tab, CR, LF).
std::string trim(const std::string& s);

/// Parses the whole of s as a finite double: no trailing characters, no overflow, no inf/nan.
bool parseDouble(const std::string& s, double* v);

}  // namespace tptio
