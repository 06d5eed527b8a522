// How the throwing API refuses bad input, with and without C++ exceptions (internal header).
//
// The error-code entry points (read_controller_config, Controller::create) validate everything
// first and never reach a refusal. The throwing entry points (load_controller_config, the
// constructors) throw std::invalid_argument; in a build with -fno-exceptions they cannot, so
// they print the message and abort: such a build must use the error-code entry points.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#if defined(__cpp_exceptions) || defined(__EXCEPTIONS)
#define FLEXSPACE_HAS_EXCEPTIONS 1
#else
#define FLEXSPACE_HAS_EXCEPTIONS 0
#endif

namespace flexspace::detail {

//! Throws std::invalid_argument(message); without exceptions, prints it and aborts.
[[noreturn]] void refuse(const std::string& message);

//! Copies `message` into buf[0..capacity) (truncated, always NUL-terminated when capacity > 0).
void copy_message(std::string_view message, char* buf, std::size_t capacity) noexcept;

}  // namespace flexspace::detail
