// Number formatting for error messages (internal header, not installed).
#pragma once

#include <string>

namespace flexspace::detail {

//! Shortest of 15..17 significant digits that reads back as `v`: 0.1 prints as 0.1, not
//! 0.10000000000000001, and every value is still identified exactly.
std::string format_number(double v);

}  // namespace flexspace::detail
