// Controller configuration file for flight builds: a plain-text `key = value` file that the
// Python side writes (flexspace.flight_config.write_controller_config) and C++ reads with no
// Python, no TOML library and no other dependency. Format: docs/config-file.md.
//
//   format = flexspace-controller 2          (required first line)
//   # comment
//   kp = 1 1 1
//   rbf.centres = -1 -1 ... <backslash>
//                 0 0 ...          (a trailing backslash continues the value on the next line)
//   end = fnv1a64 0123456789abcdef            (required last line: FNV-1a 64 of every byte before it)
//
// Not for the hot loop: loading and saving allocate. Two ways in: the error-code entry points
// (read_controller_config*, never throw: for flight builds, with or without -fno-exceptions) and
// the throwing ones (load/parse_controller_config: the same reader, the refusal thrown as
// std::invalid_argument; used by Python and tools).
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <string_view>

#include "flexspace/control/controller.hpp"

namespace flexspace {

//! The version named on the required first line `format = flexspace-controller 2`.
inline constexpr const char* kControllerConfigFormat = "flexspace-controller 2";

//! Files larger than this are refused before parsing (a controller file is a few kB; the bound
//! keeps a wrong path such as /dev/zero from being read forever).
inline constexpr std::size_t kMaxControllerConfigBytes = std::size_t{16} << 20;  // 16 MiB

//! FNV-1a 64-bit hash of `bytes` (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
std::uint64_t fnv1a64(std::string_view bytes) noexcept;

//! The end-marker line for a file whose content before it is `content`:
//! "end = fnv1a64 <16 lowercase hex digits>\n". `content` must end with '\n'.
std::string controller_config_end_line(std::string_view content);

//! The error-code reader: parses the file at `path` (regular file, at most
//! kMaxControllerConfigBytes) into `out` and returns kOk, or returns kBadConfig with the refusal
//! (the same text load_controller_config throws) in message[0..capacity), `out` untouched.
//! Never throws.
Status read_controller_config(const std::string& path, ControllerConfig& out, char* message,
                              std::size_t capacity) noexcept;

//! The same from a whole file's text (`source_name` prefixes the messages).
Status read_controller_config_text(std::string_view text, const std::string& source_name, ControllerConfig& out,
                                   char* message, std::size_t capacity) noexcept;

//! Reads and parses the file at `path` (see parse_controller_config_text).
//! Throws std::invalid_argument whose message starts with "<path>:<line>: key '<key>': " (or
//! "<path>: " for whole-file problems: unreadable, too large, damaged, invalid combination).
ControllerConfig load_controller_config(const std::string& path);

//! Parses a whole file's text. Refused: an empty text, a carriage return anywhere (CR-only and
//! CRLF files), control bytes, a first line other than the `format` header, a last line other
//! than the end marker, a checksum that does not match, unknown or repeated keys, a missing
//! required key (the controller kind, gains, sizes, the nominal model, what the chosen parts
//! need), malformed numbers, wrong counts, values outside the plausible range of their key and
//! keys that do not fit the chosen trajectory kind, a schedule axis without its partner. Then a
//! Controller is built (validation_error: every field of every structure in use) and stepped at
//! the trajectory's t = 0 state; a non-finite result is refused, naming the suspect keys. Then
//! sense: the observer-LQR gains must hold the rigid arm (spectral radius of the rigid error
//! loop < 1 at every schedule node), and with safety.torque_limit the nominal model's torque
//! along the trajectory must stay within it (an edited plant mass shows there).
ControllerConfig parse_controller_config_text(std::string_view text, const std::string& source_name);

//! The same from a stream (at most kMaxControllerConfigBytes are read).
ControllerConfig parse_controller_config(std::istream& in, const std::string& source_name);

//! Writes every field of `config` (doubles in their shortest round-trip form, so
//! load(save(c)) == c exactly) to a temporary file of its own beside `path` (created
//! exclusively, so concurrent writers never share one), then renames it over `path` (a reader
//! never sees half a file). Throws std::invalid_argument naming the path on failure.
void save_controller_config(const ControllerConfig& config, const std::string& path);

//! The same to a stream (header first, end marker with the checksum last).
void write_controller_config(const ControllerConfig& config, std::ostream& out);

//! One-line human-readable summary (n_modes, trajectory kind, gains, RBF size, hybrid on/off).
std::string summarize_controller_config(const ControllerConfig& config);

}  // namespace flexspace
