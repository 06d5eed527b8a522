// Controller configuration file for flight builds: a plain-text `key = value` file that the
// Python side writes (flexspace.flight_config.write_controller_config) and C++ reads with no
// Python, no TOML library and no other dependency. Format: docs/config-file.md.
//
//   # comment
//   format = flexspace-controller 1
//   kp = 1 1 1
//   rbf.centres = -1 -1 ... <backslash>
//                 0 0 ...          (a trailing backslash continues the value on the next line)
//
// Not for the hot loop: loading and saving allocate and throw.
#pragma once

#include <iosfwd>
#include <string>

#include "flexspace/control/controller.hpp"

namespace flexspace {

//! The `format = ...` line the writer emits and the reader accepts.
inline constexpr const char* kControllerConfigFormat = "flexspace-controller 1";

//! Parses the file at `path`. Keys that are absent keep ControllerConfig's defaults; unknown or
//! repeated keys, malformed numbers, wrong counts and keys that do not fit the chosen trajectory
//! kind are errors. The result is then validated by constructing a Controller (n_modes =
//! nominal.n_modes), so a config that loads is a config that runs.
//! Throws std::invalid_argument whose message starts with "<path>:<line>: key '<key>': " (or
//! "<path>: " for whole-file problems such as an unreadable file or an invalid combination).
ControllerConfig load_controller_config(const std::string& path);

//! The same from a stream (`source_name` stands for the path in error messages).
ControllerConfig parse_controller_config(std::istream& in, const std::string& source_name);

//! Writes every field of `config` (doubles with 17 significant digits, so load(save(c)) == c
//! exactly). Throws std::invalid_argument if the file cannot be written.
void save_controller_config(const ControllerConfig& config, const std::string& path);

//! The same to a stream.
void write_controller_config(const ControllerConfig& config, std::ostream& out);

//! One-line human-readable summary (n_modes, trajectory kind, gains, RBF size, hybrid on/off).
std::string summarize_controller_config(const ControllerConfig& config);

}  // namespace flexspace
