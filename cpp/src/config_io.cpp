// Controller configuration file: reader and writer. Format: docs/config-file.md.
//
// Reading is layered so that each layer refuses what it can prove wrong before the next one
// runs: bytes (size bound, no CR, no control bytes) -> frame (header first line, end marker
// with the FNV-1a 64 checksum last) -> lines -> the key table (one row per key: requirement,
// plausible range, handler) -> cross-key counts -> Controller construction -> one evaluation.
#include "flexspace/control/config_io.hpp"

#include <Eigen/Eigenvalues>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <istream>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "flexspace/dynamics/data.hpp"
#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/dynamics/mode_shapes.hpp"
#include "refuse.hpp"

namespace flexspace {

namespace {

constexpr const char* kEndPrefix = "end = fnv1a64 ";
constexpr std::size_t kHexDigits = 16;

// ---------------------------------------------------------------------------------------------
// Lexing: lines -> entries (key, value tokens, line number)

struct Entry {
  std::string key;
  std::vector<std::string> tokens;
  int line = 0;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  std::string tok;
  while (is >> tok) out.push_back(tok);
  return out;
}

std::string fmt(double v);  // shortest round-trip text (the writer's)

std::string printable(std::string_view s, std::size_t max_chars = 60) {
  std::string out;
  for (const char ch : s.substr(0, max_chars)) {
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x20 && u < 0x7f) {
      out += ch;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    }
  }
  if (s.size() > max_chars) out += "...";
  return out;
}

//! Plausible values of a numeric key: finite, sign and zero as allowed, and a non-zero magnitude
//! in [min_abs, max_abs]. The bounds are wide (many decades around any real manipulator); what
//! they exclude are values such as l2 = 1e300 or input_scale = 1e-310 that load but make the
//! first controller step overflow.
struct Range {
  double min_abs, max_abs;
  bool negative, zero;
  const char* unit;
};

constexpr Range kMass{1e-6, 1e9, false, false, "kg"};
constexpr Range kLength{1e-6, 1e4, false, false, "m"};
constexpr Range kOffsetLength{1e-6, 1e4, false, true, "m"};
constexpr Range kInertia{1e-9, 1e12, false, false, "kg m^2"};
constexpr Range kDensity{1e-9, 1e6, false, false, "kg/m"};
constexpr Range kStiffness{1e-9, 1e12, false, false, "N m^2"};
constexpr Range kDamping{1e-12, 10.0, false, true, "-"};
constexpr Range kRotorInertia{1e-12, 1e6, false, true, "kg m^2"};
constexpr Range kGearRatio{1e-3, 1e5, false, false, "-"};
constexpr Range kTipMass{1e-9, 1e9, false, true, "kg"};
constexpr Range kTipInertia{1e-12, 1e12, false, true, "kg m^2"};
constexpr Range kModelScale{1e-3, 1e3, false, false, "-"};
constexpr Range kBiasScale{1e-3, 1e3, false, true, "-"};
constexpr Range kKp{1e-9, 1e12, false, false, "1/s^2"};
constexpr Range kKv{1e-9, 1e6, false, false, "1/s"};
constexpr Range kScaledValue{1e-300, 1e6, true, true, "scaled input units"};
constexpr Range kInputOffset{1e-300, 1e6, true, true, "feature units"};
constexpr Range kInputScale{1e-9, 1e9, false, false, "feature units"};
constexpr Range kWidth{1e-9, 1e9, false, false, "scaled input units"};
constexpr Range kGamma{1e-300, 1e9, false, true, "-"};
constexpr Range kLyapunov{1e-300, 1e12, true, true, "-"};
constexpr Range kWeightNorm{1e-300, 1e12, false, true, "N m"};
constexpr Range kSigma{1e-300, 1e6, false, true, "1/s"};
constexpr Range kWeight{1e-300, 1e9, true, true, "N m"};
constexpr Range kGeneratorDamping{1e-300, 1e6, false, true, "1/s"};
constexpr Range kGeneratorStiffness{1e-300, 1e9, false, true, "1/s^2"};
constexpr Range kLqrGain{1e-300, 1e9, true, true, "N m per state unit"};
constexpr Range kScheduleAngle{1e-300, 100.0, true, true, "rad"};
constexpr Range kControlPeriod{1e-6, 10.0, false, false, "s"};
constexpr Range kObserverGain{1e-6, 1.0, false, false, "-"};
constexpr Range kObserverLqrGain{1e-300, 1e12, true, true, "rad/s^2 per state unit"};
constexpr Range kFilterEntry{1e-300, 1e15, true, true, "design units"};
constexpr Range kTorqueLimit{1e-6, 1e9, false, false, "N m"};
constexpr Range kTorqueRateLimit{1e-6, 1e12, false, false, "N m/s"};
constexpr Range kGaugeStation{1e-6, 1e4, false, true, "m"};
constexpr Range kRadius{1e-300, 1e6, false, true, "-"};
constexpr Range kFraction{1e-300, 10.0, false, true, "-"};
constexpr Range kPayload{1e-300, 1e9, false, true, "kg"};
constexpr Range kBlendTime{1e-6, 1e4, false, true, "s"};  // 0 = off; below 1 us the blend overflows
constexpr Range kAngle{1e-300, 1e3, true, true, "rad"};
constexpr Range kRate{1e-300, 1e4, true, true, "rad/s"};
constexpr Range kAcceleration{1e-300, 1e6, true, true, "rad/s^2"};
constexpr Range kTime{1e-300, 1e7, true, true, "s"};
constexpr Range kDuration{1e-6, 1e7, false, false, "s"};
constexpr Range kTimeTolerance{1e-6, 0.5, false, false, "periods"};
constexpr Range kAngleBound{1e-6, 1e3, false, false, "rad"};
constexpr Range kRateBound{1e-6, 1e4, false, false, "rad/s"};
constexpr Range kModalBound{1e-12, 1e3, false, false, "m"};
constexpr Range kModalRateBound{1e-12, 1e6, false, false, "m/s"};
constexpr Range kErrorBound{1e-12, 1e3, false, false, "rad"};
constexpr Range kSettleTime{1e-300, 1e7, false, true, "s"};

std::string range_text(const Range& r) {
  std::ostringstream os;
  os << "plausible: ";
  if (r.negative) os << "|v| ";
  if (r.zero) os << "0 or ";
  os << r.min_abs << ".." << r.max_abs << " " << r.unit;
  return os.str();
}

// Reads without throwing: fail() records the first refusal and returns, every accessor stays
// safe to call after it (dummy values, bounds-checked), and the parse returns at the next check
// of failed(). So the same code serves the throwing API and the error-code one, with or without
// C++ exceptions.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  void fail(int line, const std::string& key, const std::string& what) const {
    if (failed()) return;
    std::ostringstream os;
    os << source_ << ":" << line << ": ";
    if (!key.empty()) os << "key '" << key << "': ";
    os << what;
    error_ = os.str();
  }
  void fail(const Entry& e, const std::string& what) const { fail(e.line, e.key, what); }
  void fail_file(const std::string& what) const {
    if (!failed()) error_ = source_ + ": " + what;
  }
  bool failed() const noexcept { return !error_.empty(); }
  const std::string& error() const noexcept { return error_; }

  //! Splits `text` (every line ends with '\n') into entries.
  std::vector<Entry> lex(std::string_view text) const {
    std::vector<Entry> entries;
    std::vector<std::string> lines;
    for (std::size_t b = 0; b < text.size();) {
      const std::size_t e = text.find('\n', b);
      lines.emplace_back(text.substr(b, e - b));
      b = e + 1;
    }
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const int first_line = static_cast<int>(i) + 1;
      std::string value = strip_comment(lines[i]);
      // A trailing backslash continues the value on the next line.
      while (!trim(value).empty() && trim(value).back() == '\\') {
        value = trim(value);
        value.pop_back();
        if (++i >= lines.size()) {
          fail(first_line, "", "the file ends after a continuation backslash");
          return entries;
        }
        value += ' ';
        value += strip_comment(lines[i]);
      }
      value = trim(value);
      if (value.empty()) continue;
      const auto eq = value.find('=');
      if (eq == std::string::npos) {
        fail(first_line, "", "expected 'key = value', got '" + printable(value) + "'");
        return entries;
      }
      Entry e;
      e.key = trim(value.substr(0, eq));
      e.line = first_line;
      if (e.key.empty()) fail(first_line, "", "missing key before '='");
      if (e.key.find_first_of(" \t") != std::string::npos) fail(first_line, printable(e.key), "a key has no spaces");
      if (failed()) return entries;
      e.tokens = split_ws(value.substr(eq + 1));
      entries.push_back(std::move(e));
    }
    return entries;
  }

  // --- value conversions -------------------------------------------------------------------
  double number(const Entry& e, std::size_t i) const {
    if (i >= e.tokens.size()) return 0.0;  // only after a count refusal
    const std::string& t = e.tokens[i];
    const char* b = t.data();
    const char* end = t.data() + t.size();
    if (b != end && *b == '+') ++b;  // from_chars takes no '+'; one sign only ("+-1" is no number)
    double v = 0.0;
    const auto r = std::from_chars(b, end, v);
    if (r.ec != std::errc() || r.ptr != end || (b != t.data() && b != end && (*b == '-' || *b == '+'))) {
      fail(e, "value #" + std::to_string(i + 1) + " '" + printable(t) + "' is not a number");
      return 0.0;
    }
    return v;
  }
  std::vector<double> numbers(const Entry& e) const {
    std::vector<double> v(e.tokens.size());
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = number(e, i);
    return v;
  }
  void count(const Entry& e, std::size_t expected) const {
    if (e.tokens.size() != expected) {
      fail(e, "expected " + std::to_string(expected) + " value" + (expected == 1 ? "" : "s") + ", got " +
                  std::to_string(e.tokens.size()));
    }
  }
  double scalar(const Entry& e) const {
    count(e, 1);
    return number(e, 0);
  }
  Vector3 vector3(const Entry& e) const {
    count(e, 3);
    return Vector3(number(e, 0), number(e, 1), number(e, 2));
  }
  int integer(const Entry& e, std::size_t i) const {
    if (i >= e.tokens.size()) return 0;  // only after a count refusal
    const std::string& t = e.tokens[i];
    int v = 0;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    if (r.ec != std::errc() || r.ptr != t.data() + t.size()) {
      fail(e, "value #" + std::to_string(i + 1) + " '" + printable(t) + "' is not an integer");
      return 0;
    }
    return v;
  }
  int integer(const Entry& e) const {
    count(e, 1);
    return integer(e, 0);
  }
  bool boolean(const Entry& e) const {
    count(e, 1);
    if (e.tokens.size() != 1) return false;
    const std::string& t = e.tokens[0];
    if (t == "true" || t == "1") return true;
    if (t == "false" || t == "0") return false;
    fail(e, "'" + printable(t) + "' is not a boolean (true or false)");
    return false;
  }
  //! One of `choices`, or "" after a refusal.
  std::string word(const Entry& e, std::initializer_list<const char*> choices) const {
    count(e, 1);
    if (e.tokens.size() != 1) return {};
    for (const char* c : choices)
      if (e.tokens[0] == c) return e.tokens[0];
    std::string list;
    for (const char* c : choices) list += std::string(list.empty() ? "" : ", ") + c;
    fail(e, "'" + printable(e.tokens[0]) + "' is not one of: " + list);
    return {};
  }
  //! Every value of `e` within `r`; returns the value furthest (in decades) from 1, for naming
  //! suspects when a later check fails.
  double check_range(const Entry& e, const Range& r) const {
    double extreme = 1.0;
    for (std::size_t i = 0; i < e.tokens.size(); ++i) {
      const double v = number(e, i);
      const double a = std::fabs(v);
      const bool ok = std::isfinite(v) && (v == 0.0 ? r.zero : (v > 0.0 || r.negative) && a >= r.min_abs &&
                                                                      a <= r.max_abs);
      if (!ok) {
        fail(e, (e.tokens.size() > 1 ? "value #" + std::to_string(i + 1) + " " : std::string("value ")) +
                    printable(e.tokens[i]) + " is not plausible (" + range_text(r) + ")");
        return extreme;
      }
      if (v != 0.0 && std::fabs(std::log10(a)) > std::fabs(std::log10(std::fabs(extreme)))) extreme = v;
    }
    return extreme;
  }

 private:
  static std::string strip_comment(const std::string& s) {
    const auto h = s.find('#');
    return h == std::string::npos ? s : s.substr(0, h);
  }
  std::string source_;
  mutable std::string error_;
};

// ---------------------------------------------------------------------------------------------
// The frame: bytes, header, end marker

int line_of(std::string_view text, std::size_t pos) {
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
}

//! Checks bytes, header and end marker; returns the content before the end marker.
std::string_view check_frame(const Reader& rd, std::string_view text) {
  if (text.empty()) {
    rd.fail_file("the file is empty (a controller configuration starts with 'format = " +
                 std::string(kControllerConfigFormat) + "')");
    return {};
  }
  if (const auto cr = text.find('\r'); cr != std::string_view::npos) {
    rd.fail(line_of(text, cr), "",
            "carriage return (CR) found: the file must use LF line endings; CR-only and CRLF files are refused "
            "rather than guessed at (convert with dos2unix, then reseal)");
    return {};
  }
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto u = static_cast<unsigned char>(text[i]);
    if ((u < 0x20 && u != '\t' && u != '\n') || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "0x%02x", u);
      rd.fail(line_of(text, i), "", std::string("control byte ") + buf + " at offset " + std::to_string(i) +
                                        ": not a controller configuration text file");
      return {};
    }
  }
  // Header: line 1 must be the format line (no comment before it, so `head -c` of another file
  // or a file of another version is recognised at once).
  const std::string_view first = text.substr(0, text.find('\n'));
  const std::string header = std::string("format = ") + kControllerConfigFormat;
  if (first != header) {
    const std::string f(first);
    const auto eq = f.find('=');
    if (eq != std::string::npos && trim(f.substr(0, eq)) == "format") {
      rd.fail(1, "format",
              "unsupported format '" + printable(trim(f.substr(eq + 1))) + "' (this reader understands '" +
                  kControllerConfigFormat +
                  "'; version 1 files carry no checksum and let the controller kind default: regenerate them "
                  "with a flexspace writer)");
      return {};
    }
    rd.fail(1, "", "the first line must be the header '" + header + "', got '" + printable(first) + "'");
    return {};
  }
  // End marker: the last line, followed by nothing but its newline.
  const std::string marker_help = std::string("the last line must be the end marker '") + kEndPrefix +
                                  "<16 hex digits>' (FNV-1a 64 of every byte before it)";
  if (text.back() != '\n') {
    rd.fail(line_of(text, text.size() - 1), "",
            "the file does not end with a newline: it is truncated (" + marker_help + ")");
    return {};
  }
  const std::size_t last_begin = text.rfind('\n', text.size() - 2) == std::string_view::npos
                                     ? 0
                                     : text.rfind('\n', text.size() - 2) + 1;
  const std::string_view last = text.substr(last_begin, text.size() - 1 - last_begin);
  const int last_line = line_of(text, last_begin);
  const std::string_view prefix(kEndPrefix);
  const bool hex_ok = last.size() == prefix.size() + kHexDigits && last.substr(0, prefix.size()) == prefix &&
                      std::all_of(last.begin() + static_cast<std::ptrdiff_t>(prefix.size()), last.end(),
                                  [](char ch) { return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f'); });
  if (!hex_ok) {
    rd.fail(last_line, "",
            marker_help + ", got '" + printable(last) + "': the file is truncated, or was not written by a flexspace "
                                                        "writer");
    return {};
  }
  const std::string_view content = text.substr(0, last_begin);
  const std::string expected = controller_config_end_line(content);
  if (expected.compare(0, expected.size() - 1, last) != 0) {
    rd.fail(last_line, "end",
            "checksum mismatch: the marker says " + std::string(last.substr(prefix.size())) +
                ", the content before it hashes to " + expected.substr(prefix.size(), kHexDigits) +
                ": the file was damaged or edited after it was written (after a deliberate edit, reseal it with "
                "'python -m flexspace.flight_config seal FILE')");
    return {};
  }
  return content;
}

std::string read_bounded(std::istream& in, const Reader& rd) {
  std::string text;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxControllerConfigBytes) {
      rd.fail_file("larger than " + std::to_string(kMaxControllerConfigBytes) +
                   " bytes (16 MiB): not a controller configuration file");
      return {};
    }
  }
  if (in.bad()) rd.fail_file("read error (a directory, or an I/O error)");
  return text;
}

// ---------------------------------------------------------------------------------------------
// The key table

//! When a key must be present, decided after the whole file is read (so it may depend on the
//! controller kind); nullptr = optional (its default is documented in docs/config-file.md).
using Need = bool (*)(const ControllerConfig&);
bool always(const ControllerConfig&) { return true; }
bool with_rbf(const ControllerConfig& c) { return c.use_rbf; }
bool with_projection(const ControllerConfig& c) { return c.use_rbf && c.rbf.bound == WeightBound::kProjection; }
bool with_sigma(const ControllerConfig& c) { return c.use_rbf && c.rbf.bound == WeightBound::kSigma; }
bool with_hybrid(const ControllerConfig& c) { return c.hybrid.enabled; }
bool with_observer_lqr(const ControllerConfig& c) { return c.structure == ControlStructure::kObserverLqr; }
bool with_output_feedback(const ControllerConfig& c) { return c.structure == ControlStructure::kOutputFeedback; }
constexpr Need kOptional = nullptr;

struct Key {
  const char* name;
  Need need;
  const Range* range;  //!< nullptr for words, booleans, integers
  std::function<void(const Entry&)> read;
};

// Trajectory fields (the kind decides which are allowed and which are required).
struct TrajectoryField {
  const char* name;
  const Range* range;
  bool required;
};

const std::map<std::string, std::vector<TrajectoryField>>& trajectory_fields_by_kind() {
  static const std::map<std::string, std::vector<TrajectoryField>> m = {
      {"paper", {}},
      {"sinusoid",
       {{"offset", &kAngle, false},
        {"amplitude", &kAngle, true},
        {"angular_frequency", &kRate, true},
        {"phase", &kAngle, false}}},
      {"constant", {{"position", &kAngle, true}}},
      {"quintic",
       {{"start", &kAngle, true}, {"goal", &kAngle, true}, {"t_start", &kTime, false}, {"duration", &kDuration, true}}},
      {"table",
       {{"time", &kTime, true},
        {"table_position", &kAngle, true},
        {"table_velocity", &kRate, true},
        {"table_acceleration", &kAcceleration, true}}},
  };
  return m;
}

const TrajectoryField* trajectory_field(const std::string& kind, const std::string& name) {
  for (const TrajectoryField& f : trajectory_fields_by_kind().at(kind))
    if (name == f.name) return &f;
  return nullptr;
}

struct TrajectoryFields {
  const Entry* kind = nullptr;
  std::map<std::string, const Entry*> fields;  // "offset" -> entry
};

//! The trajectory the fields describe; the paper's after a refusal (recorded in rd).
DesiredTrajectory build_trajectory(const Reader& rd, const TrajectoryFields& tf) {
  const std::string kind = tf.kind->tokens[0];
  for (const auto& [name, entry] : tf.fields) {
    const TrajectoryField* f = trajectory_field(kind, name);
    if (!f) {
      rd.fail(*entry, "not used by trajectory = " + kind);
      return DesiredTrajectory::paper();
    }
    rd.check_range(*entry, *f->range);
  }
  for (const TrajectoryField& f : trajectory_fields_by_kind().at(kind)) {
    if (f.required && !tf.fields.count(f.name)) {
      rd.fail(tf.kind->line, "trajectory", "trajectory = " + kind + " needs trajectory." + f.name);
    }
  }
  if (rd.failed()) return DesiredTrajectory::paper();
  const auto get = [&](const char* name) -> const Entry* {
    const auto it = tf.fields.find(name);
    return it == tf.fields.end() ? nullptr : it->second;
  };
  // The factories' own checks, asked first (they would throw).
  const auto accept = [&](const std::string& error) {
    if (!error.empty()) rd.fail(tf.kind->line, "trajectory", error);
    return !rd.failed();
  };
  if (kind == "paper") return DesiredTrajectory::paper();
  if (kind == "sinusoid") {
    SinusoidSpec s;
    if (const Entry* e = get("offset")) s.offset = rd.vector3(*e);
    s.amplitude = rd.vector3(*get("amplitude"));
    s.angular_frequency = rd.vector3(*get("angular_frequency"));
    if (const Entry* e = get("phase")) s.phase = rd.vector3(*e);
    return accept(validation_error(s)) ? DesiredTrajectory::sinusoid(s) : DesiredTrajectory::paper();
  }
  if (kind == "constant") {
    const Vector3 position = rd.vector3(*get("position"));
    return accept(position.allFinite() ? std::string() : "constant position is not finite")
               ? DesiredTrajectory::constant(position)
               : DesiredTrajectory::paper();
  }
  if (kind == "quintic") {
    QuinticSpec s;
    s.start = rd.vector3(*get("start"));
    s.goal = rd.vector3(*get("goal"));
    if (const Entry* e = get("t_start")) s.t_start = rd.scalar(*e);
    s.duration = rd.scalar(*get("duration"));
    return accept(validation_error(s)) ? DesiredTrajectory::quintic(s) : DesiredTrajectory::paper();
  }
  // table: time has N knots, the three others 3N numbers (one row of 3 per knot).
  TableSpec s;
  s.time = rd.numbers(*get("time"));
  const auto rows = [&](const char* name, std::vector<Vector3>& out) {
    const Entry& e = *get(name);
    rd.count(e, 3 * s.time.size());
    const std::vector<double> v = rd.numbers(e);
    out.resize(s.time.size());
    if (v.size() != 3 * s.time.size()) return;  // refused by count
    for (std::size_t k = 0; k < s.time.size(); ++k) out[k] = Vector3(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
  };
  rows("table_position", s.position);
  rows("table_velocity", s.velocity);
  rows("table_acceleration", s.acceleration);
  return accept(validation_error(s)) ? DesiredTrajectory::table(s) : DesiredTrajectory::paper();
}

bool is_paper_trajectory(const DesiredTrajectory& t) {
  if (t.kind() != TrajectoryKind::kSinusoid) return false;
  const SinusoidSpec a = t.sinusoid_spec(), b = DesiredTrajectory::paper().sinusoid_spec();
  return a.offset == b.offset && a.amplitude == b.amplitude && a.angular_frequency == b.angular_frequency &&
         a.phase == b.phase;
}

const char* shape_name(ShapeFamily f) { return f == ShapeFamily::kPolynomial ? "polynomial" : "cantilever"; }
const char* bound_name(WeightBound b) {
  switch (b) {
    case WeightBound::kProjection: return "projection";
    case WeightBound::kSigma: return "sigma";
    case WeightBound::kNone: break;
  }
  return "none";
}

//! Evaluates `controller` once at the trajectory's t = 0 state, and once with a small tracking
//! error and modal deflection (so that the adaptation law and the LQR gain are exercised too).
Status first_evaluation(Controller& controller, const DesiredTrajectory& trajectory) {
  const int n = controller.n_modes();
  TrajectorySample d;
  trajectory.evaluate(0.0, d);
  VectorX q = VectorX::Zero(kNumRigid + n), qd = VectorX::Zero(kNumRigid + n);
  ControllerOutput out;
  for (const double offset : {0.0, 1e-2}) {
    q.head<kNumRigid>() = d.position + Vector3::Constant(offset);
    qd.head<kNumRigid>() = d.velocity + Vector3::Constant(offset);
    q.tail(n).setConstant(0.1 * offset);
    qd.tail(n).setConstant(0.1 * offset);
    Status st;
    if (controller.config().structure == ControlStructure::kOutputFeedback) {
      // The flight entry from sensor outputs: the reference's state with the offset, gauges at 0.
      const OutputFeedbackConfig& of = controller.config().output_feedback;
      Measurement m;
      m.angle = q.head<kNumRigid>();
      m.rate = qd.head<kNumRigid>();
      m.curvature = GaugeVector::Constant(static_cast<Eigen::Index>(of.gauges.size()), offset);
      controller.reset();
      st = Status::kOk;
      for (int k = 0; k < 2 && st == Status::kOk; ++k) {
        m.t = k * of.period;
        st = controller.step(m, of.period, out);
      }
      controller.reset();
    } else if (controller.config().structure == ControlStructure::kObserverLqr) {
      controller.reset();
      st = controller.step(0.0, q, qd, d.acceleration, controller.config().observer_lqr.period, out);
    } else {
      const ControllerState s = controller.initial_state();
      ControllerState ds = s;
      st = controller.evaluate(0.0, q, qd, d.acceleration, s, out, ds);
      // The flight entry too: step() applies what evaluate() does not (the start blend).
      constexpr double kProbePeriod = 1e-3;  // [s] any period is valid for this structure
      controller.reset();
      for (int k = 0; k < 2 && st == Status::kOk; ++k) {
        st = controller.step(k * kProbePeriod, q, qd, d.acceleration, kProbePeriod, out);
      }
      controller.reset();
    }
    // The monitor may judge the probe's offset (a tight tracking_error): that is not a failure.
    if (st != Status::kOk && !is_monitor_status(st)) return st;
  }
  controller.reset();
  return Status::kOk;
}

//! Empty, or why the observer-LQR gains cannot hold even the rigid arm. Under computed torque the
//! rigid error obeys e'' = u exactly on the nominal model; with u = -K x held over T and the
//! integral xi_{k+1} = xi_k + T e_k, the rigid part (xi, e, e') of x has the 9 x 9 one-period
//! map below. Its spectral radius is below 1 for every design that works (the modal columns
//! only perturb it); a negated or mis-scaled K puts it far above.
std::string rigid_loop_error(const ControllerConfig& c) {
  if (c.structure != ControlStructure::kObserverLqr) return {};
  const ObserverLqrConfig& o = c.observer_lqr;
  const int n = c.nominal.params.n_modes, m = 2 * n + 3 * kNumRigid;
  const double T = o.period;
  using Matrix9 = Eigen::Matrix<double, 3 * kNumRigid, 3 * kNumRigid>;
  Matrix9 A = Matrix9::Identity();
  Eigen::Matrix<double, 3 * kNumRigid, kNumRigid> B = Eigen::Matrix<double, 3 * kNumRigid, kNumRigid>::Zero();
  A.block<kNumRigid, kNumRigid>(0, kNumRigid).diagonal().setConstant(T);      // xi += T e
  A.block<kNumRigid, kNumRigid>(kNumRigid, 2 * kNumRigid).diagonal().setConstant(T);  // e += T e'
  B.block<kNumRigid, kNumRigid>(kNumRigid, 0).diagonal().setConstant(0.5 * T * T);
  B.block<kNumRigid, kNumRigid>(2 * kNumRigid, 0).diagonal().setConstant(T);
  const std::size_t nodes = o.K.size() / (kNumRigid * static_cast<std::size_t>(m));
  const std::size_t n2 = o.schedule_theta2.empty() ? 1 : o.schedule_theta2.size();
  for (std::size_t k = 0; k < nodes; ++k) {
    Eigen::Matrix<double, kNumRigid, 3 * kNumRigid> Kr;
    const int rigid_columns[3] = {0, kNumRigid, 2 * kNumRigid + n};  // xi, e, e' within x
    for (int i = 0; i < kNumRigid; ++i) {
      for (int b = 0; b < 3; ++b) {
        for (int j = 0; j < kNumRigid; ++j) {
          Kr(i, b * kNumRigid + j) = o.K[(k * kNumRigid + i) * static_cast<std::size_t>(m) + rigid_columns[b] + j];
        }
      }
    }
    const Matrix9 closed = A - B * Kr;
    const double radius = Eigen::EigenSolver<Matrix9>(closed, false).eigenvalues().cwiseAbs().maxCoeff();
    if (!(radius < 1.0)) {
      std::string node;
      if (!o.schedule_theta1.empty()) {
        node = " at schedule node (th1, th2) = (" + fmt(o.schedule_theta1[k / n2]) + ", " +
               fmt(o.schedule_theta2[k % n2]) + ") rad";
      }
      return "observer_lqr.K" + node + ": the rigid-body error loop (xi, e, e') under u = -K x at T = " + fmt(T) +
             " s has spectral radius " + fmt(radius) +
             " >= 1: these gains do not hold even the rigid arm (a sign or unit error, or gains of another period)";
    }
  }
  return {};
}

//! Spectral radius of a square matrix (0 for an empty one).
double spectral_radius(const Eigen::MatrixXd& A) {
  if (A.rows() == 0) return 0.0;
  return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues().cwiseAbs().maxCoeff();
}

//! Empty, or why the output-feedback design in the file is not a design for the file's own plant
//! model, or holds not even that model. Three checks, each exact for a file the design tool wrote:
//! - the one-period map is the zero-order hold of the nominal plant linearized at the recorded
//!   design point: with Ac, Bc its continuous-time matrices, exp(Ac T) = Ad and the input integral
//!   Bgen = int_0^T exp(Ac s) ds Bc satisfy Ac Bgen = (Ad - I) Bc and Ac Ad = Ad Ac (an edited
//!   mass, stiffness or rotor moves the residual from ~1e-15 to ~1e-5 per per cent);
//! - the LQR loop on (xi, z, z', p) under u = -K s, with the file's Ad, Bd and the torque in
//!   flight, has spectral radius below 1 (a negated or mis-scaled K does not);
//! - the filter's error map (I - L Cy) Af has spectral radius below 1 (a negated L does not).
std::string output_feedback_error(const Controller& controller, const ControllerConfig& c) {
  if (c.structure != ControlStructure::kOutputFeedback) return {};
  using Matrix = Eigen::MatrixXd;
  const OutputFeedbackConfig& o = c.output_feedback;
  const int n = c.nominal.params.n_modes, nd = kNumRigid + n, ns = 2 * nd, G = static_cast<int>(o.gauges.size());
  const double T = o.period;
  const auto rows = [](const std::vector<double>& v, int r, int cols) {
    Matrix M(r, cols);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < cols; ++j) M(i, j) = v[static_cast<std::size_t>(i) * cols + j];
    return M;
  };
  const Matrix Ad = rows(o.Ad, ns, ns), Bd = rows(o.Bd, ns, kNumRigid), Bf = rows(o.Bf, ns, n);
  const Matrix L = rows(o.L, ns + kNumRigid, 2 * kNumRigid + G), K = rows(o.K, kNumRigid, ns + 2 * kNumRigid);

  if (std::isfinite(o.design_point[0]) && std::isfinite(o.design_point[1])) {
    const Model& model = controller.nominal().model();
    Data data(model);
    VectorX q = VectorX::Zero(nd);
    q(1) = o.design_point[0];
    q(2) = o.design_point[1];
    const Matrix M = mass_matrix(model, data, q);
    const Matrix Minv = M.inverse();
    Matrix Ac = Matrix::Zero(ns, ns), Bc = Matrix::Zero(ns, nd), Bgen(ns, nd);
    Ac.block(0, nd, nd, nd).setIdentity();
    Ac.block(nd, kNumRigid, nd, n) = -Minv.rightCols(n) * Matrix(model.stiffness());
    Ac.block(nd, nd + kNumRigid, nd, n) = -Minv.rightCols(n) * Matrix(model.damping());
    Bc.bottomRows(nd) = Minv;
    Bgen << Bd, Bf;
    const Matrix lhs = Ac * Bgen, rhs = (Ad - Matrix::Identity(ns, ns)) * Bc;
    const double input_residual = (lhs - rhs).norm() / std::max(rhs.norm(), 1e-300);
    const double commute_residual = (Ac * Ad - Ad * Ac).norm() / std::max((Ac * Ad).norm(), 1e-300);
    constexpr double kModelTolerance = 1e-8;  // exact designs: ~1e-15; a 1 % edit of m1: ~4e-5
    if (!(input_residual <= kModelTolerance && commute_residual <= kModelTolerance)) {
      return "output_feedback.Ad/Bd/Bf are not the one-period map of the file's nominal plant (m1 = " +
             fmt(c.nominal.params.m1) + " kg, EI = " + fmt(c.nominal.params.EI) + " N m^2, rho = " +
             fmt(c.nominal.params.rho) + " kg/m, tip mass " + fmt(c.nominal.params.tip_mass) +
             " kg) linearized at the design point (th1, th2) = (" + fmt(o.design_point[0]) + ", " +
             fmt(o.design_point[1]) + ") rad: relative residual " + fmt(std::max(input_residual, commute_residual)) +
             " > " + fmt(kModelTolerance) +
             " (the plant or the matrices were edited after the design: the recorded check no longer applies)";
    }
  }

  const int m = ns + 2 * kNumRigid;
  Matrix As = Matrix::Zero(m, m), Bs = Matrix::Zero(m, kNumRigid);
  As.topLeftCorner(kNumRigid, kNumRigid).setIdentity();
  As.block(0, kNumRigid, kNumRigid, kNumRigid).diagonal().setConstant(T);
  As.block(kNumRigid, kNumRigid, ns, ns) = Ad;
  As.block(kNumRigid, kNumRigid + ns, ns, kNumRigid) = Bd;
  Bs.bottomRows(kNumRigid).setIdentity();
  const double lqr_radius = spectral_radius(As - Bs * K);
  if (!(lqr_radius < 1.0)) {
    return "output_feedback.K: the LQR loop (xi, z, z', p) on the file's own model under u = -K s at T = " + fmt(T) +
           " s has spectral radius " + fmt(lqr_radius) +
           " >= 1: these gains do not hold even the model they were designed on (a sign or unit error, or an edit)";
  }
  const int nx = ns + kNumRigid, ny = 2 * kNumRigid + G;
  Matrix Af = Matrix::Identity(nx, nx), Cf = Matrix::Zero(ny, nx);
  Af.topLeftCorner(ns, ns) = Ad;
  Af.topRightCorner(ns, kNumRigid) = Bd;
  Cf.block(0, 0, kNumRigid, kNumRigid).setIdentity();
  Cf.block(kNumRigid, nd, kNumRigid, kNumRigid).setIdentity();
  const PlantParams& p = c.nominal.params;
  for (int j = 0; j < G; ++j)
    for (int i = 0; i < n; ++i) Cf(2 * kNumRigid + j, kNumRigid + i) = shape_function(p.shapes, i + 1, p.l2, o.gauges[j], 2);
  const double filter_radius = spectral_radius((Matrix::Identity(nx, nx) - L * Cf) * Af);
  if (!(filter_radius < 1.0)) {
    return "output_feedback.L: the filter's error map (I - L Cy) Af on the file's own model has spectral radius " +
           fmt(filter_radius) + " >= 1: the estimate diverges even on the model it was designed on";
  }
  return {};
}

//! Empty, or where the nominal model needs more torque than safety.torque_limit to follow the
//! trajectory at zero error (D0 th_d'' + C0 along it): a nominal plant or trajectory other than
//! the one the limits were designed for (an edited mass, a faster manoeuvre).
std::string feed_forward_error(const Controller& controller, const ControllerConfig& c) {
  const Vector3& limit = c.safety.torque_limit;
  if (!(limit.minCoeff() < SafetyConfig::kNone)) return {};
  const DesiredTrajectory& traj = c.trajectory;
  double t0 = 0.0, t1 = 10.0;  // periodic and constant kinds: the first 10 s
  if (traj.kind() == TrajectoryKind::kQuintic) {
    t1 = traj.quintic_spec().t_start + traj.quintic_spec().duration;
  } else if (traj.kind() == TrajectoryKind::kTable) {
    t0 = traj.table_spec().time.front();
    t1 = traj.table_spec().time.back();
  }
  NominalModel nominal = controller.nominal();
  const int n = controller.n_modes();
  VectorX q = VectorX::Zero(kNumRigid + n), qd = VectorX::Zero(kNumRigid + n);
  TrajectorySample d;
  constexpr int kSamples = 2000;
  for (int k = 0; k <= kSamples; ++k) {
    const double t = t0 + (t1 - t0) * k / kSamples;
    traj.evaluate(t, d);
    q.head<kNumRigid>() = d.position;
    qd.head<kNumRigid>() = d.velocity;
    nominal.evaluate(q, qd);
    const Vector3 tau = nominal.D0() * d.acceleration + nominal.C0();
    for (int i = 0; i < kNumRigid; ++i) {
      if (std::abs(tau(i)) > limit(i)) {
        return "the nominal model needs |tau_" + std::to_string(i) + "| = " + fmt(std::abs(tau(i))) +
               " N m at t = " + fmt(t) + " s to follow the trajectory with no error, above safety.torque_limit[" +
               std::to_string(i) + "] = " + fmt(limit(i)) +
               " N m: the nominal plant (masses, lengths) or the trajectory is not the one these limits were "
               "designed for";
      }
    }
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Writing

std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest form that round-trips
  return std::string(buf, r.ptr);
}

void put(std::ostream& os, const std::string& key, const std::string& value) {
  os << key << " = " << value << "\n";
}
void put(std::ostream& os, const std::string& key, double v) { put(os, key, fmt(v)); }
void put(std::ostream& os, const std::string& key, const Vector3& v) {
  put(os, key, fmt(v(0)) + " " + fmt(v(1)) + " " + fmt(v(2)));
}
//! A row-major matrix with `cols` numbers per line (continuation backslashes in between).
void put_rows(std::ostream& os, const std::string& key, const std::vector<double>& v, std::size_t cols) {
  os << key << " =";
  if (cols == 0) cols = v.size();
  const std::string indent(key.size() + 3, ' ');
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i > 0 && i % cols == 0) os << " \\\n" << indent;
    else os << ' ';
    os << fmt(v[i]);
  }
  os << "\n";
}
template <class Int>
void put_ints(std::ostream& os, const std::string& key, const std::vector<Int>& v) {
  os << key << " =";
  for (const Int x : v) os << ' ' << x;
  os << "\n";
}

}  // namespace

// -----------------------------------------------------------------------------------------------

std::uint64_t fnv1a64(std::string_view bytes) noexcept {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char ch : bytes) {
    h ^= static_cast<unsigned char>(ch);
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string controller_config_end_line(std::string_view content) {
  char hex[kHexDigits + 1];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a64(content)));
  return std::string(kEndPrefix) + hex + "\n";
}

namespace {

//! The configuration `text` describes, or the first refusal recorded in `rd` (then the returned
//! value is meaningless).
ControllerConfig parse_text(std::string_view text, const Reader& rd) {
  ControllerConfig c;
  if (text.size() > kMaxControllerConfigBytes) {
    rd.fail_file("larger than " + std::to_string(kMaxControllerConfigBytes) +
                 " bytes (16 MiB): not a controller configuration file");
    return c;
  }
  const std::vector<Entry> entries = rd.lex(check_frame(rd, text));
  if (rd.failed()) return c;

  PlantParams& p = c.nominal.params;
  RbfConfig& r = c.rbf;
  TrajectoryFields traj;
  // Entries whose size depends on other keys, checked once everything is read.
  const Entry *e_centres = nullptr, *e_widths = nullptr, *e_offset = nullptr, *e_scale = nullptr,
              *e_weights = nullptr, *e_kf = nullptr, *e_indices = nullptr, *e_damping = nullptr,
              *e_observer_k = nullptr;
  ObserverLqrConfig& o = c.observer_lqr;
  SafetyConfig& g = c.safety;
  OutputFeedbackConfig& of = c.output_feedback;
  const Entry* e_region[2] = {nullptr, nullptr};

  const auto plant_param = [&](double PlantParams::*field) {
    return [&rd, &p, field](const Entry& e) { p.*field = rd.scalar(e); };
  };
  const auto keep = [](const Entry*& slot, std::vector<double>& out, const Reader& reader) {
    return [&slot, &out, &reader](const Entry& e) {
      slot = &e;
      out = reader.numbers(e);
    };
  };
  // One row per key. A new key (or controller kind) is one more row: its requirement, its
  // plausible range and how it is read. Trajectory fields are in trajectory_fields_by_kind().
  const std::vector<Key> keys = {
      {"format", always, nullptr, [](const Entry&) {}},  // checked by check_frame (line 1)
      {"nominal.m0", always, &kMass, plant_param(&PlantParams::m0)},
      {"nominal.l0", always, &kLength, plant_param(&PlantParams::l0)},
      {"nominal.J0", always, &kInertia, plant_param(&PlantParams::J0)},
      {"nominal.m1", always, &kMass, plant_param(&PlantParams::m1)},
      {"nominal.l1", always, &kLength, plant_param(&PlantParams::l1)},
      {"nominal.a1", always, &kOffsetLength, plant_param(&PlantParams::a1)},
      {"nominal.J1", always, &kInertia, plant_param(&PlantParams::J1)},
      {"nominal.l2", always, &kLength, plant_param(&PlantParams::l2)},
      {"nominal.rho", always, &kDensity, plant_param(&PlantParams::rho)},
      {"nominal.EI", always, &kStiffness, plant_param(&PlantParams::EI)},
      {"nominal.n_modes", always, nullptr,
       [&](const Entry& e) {
         p.n_modes = rd.integer(e);
         if (p.n_modes < 1 || p.n_modes > kMaxModes) {
           rd.fail(e, "n_modes = " + std::to_string(p.n_modes) + " must be in 1.." + std::to_string(kMaxModes));
         }
       }},
      {"nominal.shapes", always, nullptr,
       [&](const Entry& e) {
         p.shapes = rd.word(e, {"cantilever", "polynomial"}) == "polynomial" ? ShapeFamily::kPolynomial
                                                                            : ShapeFamily::kCantilever;
       }},
      {"nominal.damping_ratio", always, &kDamping, [&](const Entry& e) { e_damping = &e; }},
      // The arm as built (optional: the paper's arm has neither rotors nor payload).
      {"nominal.rotor_inertia", kOptional, &kRotorInertia,
       [&](const Entry& e) {
         rd.count(e, 2);
         p.rotor_inertia = {rd.number(e, 0), rd.number(e, 1)};
       }},
      {"nominal.gear_ratio", kOptional, &kGearRatio,
       [&](const Entry& e) {
         rd.count(e, 2);
         p.gear_ratio = {rd.number(e, 0), rd.number(e, 1)};
       }},
      {"nominal.tip_mass", kOptional, &kTipMass, plant_param(&PlantParams::tip_mass)},
      {"nominal.tip_inertia", kOptional, &kTipInertia, plant_param(&PlantParams::tip_inertia)},
      {"nominal.mass_scale", always, &kModelScale, [&](const Entry& e) { c.nominal.mass_scale = rd.scalar(e); }},
      {"nominal.bias_scale", always, &kBiasScale, [&](const Entry& e) { c.nominal.bias_scale = rd.scalar(e); }},
      {"trajectory", always, nullptr,
       [&](const Entry& e) {
         rd.word(e, {"paper", "sinusoid", "constant", "quintic", "table"});
         traj.kind = &e;
       }},
      {"kp", always, &kKp, [&](const Entry& e) { c.kp = rd.vector3(e); }},
      {"kv", always, &kKv, [&](const Entry& e) { c.kv = rd.vector3(e); }},
      {"use_rbf", always, nullptr, [&](const Entry& e) { c.use_rbf = rd.boolean(e); }},
      {"rbf.n_nodes", with_rbf, nullptr,
       [&](const Entry& e) {
         r.n_nodes = rd.integer(e);
         if (r.n_nodes < 0 || r.n_nodes > kMaxRbfNodes) {
           rd.fail(e, "n_nodes = " + std::to_string(r.n_nodes) + " must be in 0.." + std::to_string(kMaxRbfNodes));
         }
       }},
      {"rbf.input_indices", with_rbf, nullptr,
       [&](const Entry& e) {
         e_indices = &e;
         r.input_indices.resize(e.tokens.size());
         for (std::size_t i = 0; i < e.tokens.size(); ++i) r.input_indices[i] = rd.integer(e, i);
       }},
      {"rbf.input_offset", with_rbf, &kInputOffset, keep(e_offset, r.input_offset, rd)},
      {"rbf.input_scale", with_rbf, &kInputScale, keep(e_scale, r.input_scale, rd)},
      {"rbf.centres", with_rbf, &kScaledValue, keep(e_centres, r.centres, rd)},
      {"rbf.widths", with_rbf, &kWidth, keep(e_widths, r.widths, rd)},
      {"rbf.gamma", with_rbf, &kGamma, [&](const Entry& e) { r.gamma = rd.scalar(e); }},
      {"rbf.P", with_rbf, &kLyapunov,
       [&](const Entry& e) {
         if (!e.tokens.empty()) rd.count(e, 36);  // empty: not set (RBF off)
         r.P = rd.numbers(e);
       }},
      {"rbf.bound", with_rbf, nullptr,
       [&](const Entry& e) {
         const std::string& w = rd.word(e, {"none", "projection", "sigma"});
         r.bound = w == "projection" ? WeightBound::kProjection
                   : w == "sigma"    ? WeightBound::kSigma
                                     : WeightBound::kNone;
       }},
      {"rbf.max_weight_norm", with_projection, &kWeightNorm, [&](const Entry& e) { r.max_weight_norm = rd.scalar(e); }},
      {"rbf.sigma", with_sigma, &kSigma, [&](const Entry& e) { r.sigma = rd.scalar(e); }},
      {"rbf.normalized_update", kOptional, nullptr, [&](const Entry& e) { r.normalized_update = rd.boolean(e); }},
      {"rbf.initial_weights", kOptional, &kWeight, keep(e_weights, r.initial_weights, rd)},
      {"hybrid.enabled", always, nullptr, [&](const Entry& e) { c.hybrid.enabled = rd.boolean(e); }},
      {"hybrid.a", with_hybrid, &kGeneratorDamping, [&](const Entry& e) { c.hybrid.a = rd.vector3(e); }},
      {"hybrid.b", with_hybrid, &kGeneratorStiffness, [&](const Entry& e) { c.hybrid.b = rd.vector3(e); }},
      {"hybrid.K_F", with_hybrid, &kLqrGain, keep(e_kf, c.hybrid.K_F, rd)},
      {"hybrid.schedule_theta1", kOptional, &kScheduleAngle,
       [&](const Entry& e) { c.hybrid.schedule_theta1 = rd.numbers(e); }},
      {"hybrid.schedule_theta2", kOptional, &kScheduleAngle,
       [&](const Entry& e) { c.hybrid.schedule_theta2 = rd.numbers(e); }},
      {"structure", always, nullptr,
       [&](const Entry& e) {
         const std::string& w = rd.word(e, {"paper", "observer_lqr", "output_feedback"});
         c.structure = w == "observer_lqr"      ? ControlStructure::kObserverLqr
                       : w == "output_feedback" ? ControlStructure::kOutputFeedback
                                                : ControlStructure::kPaper;
       }},
      {"start_blend", always, &kBlendTime, [&](const Entry& e) { c.start_blend.time = rd.scalar(e); }},
      {"observer_lqr.period", with_observer_lqr, &kControlPeriod, [&](const Entry& e) { o.period = rd.scalar(e); }},
      {"observer_lqr.observer_gain", with_observer_lqr, &kObserverGain,
       [&](const Entry& e) { o.observer_gain = rd.scalar(e); }},
      {"observer_lqr.prediction", with_observer_lqr, nullptr,
       [&](const Entry& e) {
         o.prediction = rd.word(e, {"commanded", "nominal_now"}) == "commanded"
                            ? ObserverLqrConfig::Prediction::kCommanded
                            : ObserverLqrConfig::Prediction::kNominalNow;
       }},
      {"observer_lqr.K", with_observer_lqr, &kObserverLqrGain, keep(e_observer_k, o.K, rd)},
      {"observer_lqr.schedule_theta1", kOptional, &kScheduleAngle,
       [&](const Entry& e) { o.schedule_theta1 = rd.numbers(e); }},
      {"observer_lqr.schedule_theta2", kOptional, &kScheduleAngle,
       [&](const Entry& e) { o.schedule_theta2 = rd.numbers(e); }},
      // The safety layer (every structure; all optional: an absent bound is no bound).
      {"safety.time_tolerance", kOptional, &kTimeTolerance, [&](const Entry& e) { g.time_tolerance = rd.scalar(e); }},
      {"safety.angle_bound", kOptional, &kAngleBound, [&](const Entry& e) { g.angle_bound = rd.vector3(e); }},
      {"safety.rate_bound", kOptional, &kRateBound, [&](const Entry& e) { g.rate_bound = rd.vector3(e); }},
      {"safety.modal_bound", kOptional, &kModalBound, [&](const Entry& e) { g.modal_bound = rd.scalar(e); }},
      {"safety.modal_rate_bound", kOptional, &kModalRateBound,
       [&](const Entry& e) { g.modal_rate_bound = rd.scalar(e); }},
      {"safety.torque_limit", kOptional, &kTorqueLimit, [&](const Entry& e) { g.torque_limit = rd.vector3(e); }},
      {"safety.tracking_error", kOptional, &kErrorBound, [&](const Entry& e) { g.tracking_error = rd.scalar(e); }},
      {"safety.t_settle", kOptional, &kSettleTime, [&](const Entry& e) { g.t_settle = rd.scalar(e); }},
      {"safety.diverged_error", kOptional, &kErrorBound, [&](const Entry& e) { g.diverged_error = rd.scalar(e); }},
      {"safety.diverged_torque", kOptional, &kTorqueLimit, [&](const Entry& e) { g.diverged_torque = rd.scalar(e); }},
      {"output_feedback.period", with_output_feedback, &kControlPeriod,
       [&](const Entry& e) { of.period = rd.scalar(e); }},
      {"output_feedback.gauges", with_output_feedback, &kGaugeStation,
       [&](const Entry& e) {
         if (e.tokens.size() > static_cast<std::size_t>(kMaxStrainGauges)) {
           rd.fail(e, std::to_string(e.tokens.size()) + " gauges, at most " + std::to_string(kMaxStrainGauges));
           return;
         }
         of.gauges = rd.numbers(e);
       }},
      {"output_feedback.Ad", with_output_feedback, &kFilterEntry, [&](const Entry& e) { of.Ad = rd.numbers(e); }},
      {"output_feedback.Bd", with_output_feedback, &kFilterEntry, [&](const Entry& e) { of.Bd = rd.numbers(e); }},
      {"output_feedback.Bf", with_output_feedback, &kFilterEntry, [&](const Entry& e) { of.Bf = rd.numbers(e); }},
      {"output_feedback.L", with_output_feedback, &kFilterEntry, [&](const Entry& e) { of.L = rd.numbers(e); }},
      {"output_feedback.K", with_output_feedback, &kFilterEntry, [&](const Entry& e) { of.K = rd.numbers(e); }},
      {"output_feedback.torque_limit", kOptional, &kTorqueLimit,
       [&](const Entry& e) { of.torque_limit = rd.vector3(e); }},
      {"output_feedback.torque_rate_limit", kOptional, &kTorqueRateLimit,
       [&](const Entry& e) { of.torque_rate_limit = rd.vector3(e); }},
      {"output_feedback.region_theta1", with_output_feedback, &kScheduleAngle,
       [&](const Entry& e) { e_region[0] = &e; }},
      {"output_feedback.region_theta2", with_output_feedback, &kScheduleAngle,
       [&](const Entry& e) { e_region[1] = &e; }},
      {"output_feedback.design_point", kOptional, &kScheduleAngle,
       [&](const Entry& e) {
         rd.count(e, 2);
         of.design_point[0] = rd.number(e, 0);
         of.design_point[1] = rd.number(e, 1);
       }},
      {"output_feedback.check.plant_n_modes", kOptional, nullptr,
       [&](const Entry& e) { of.check.plant_n_modes = rd.integer(e); }},
      {"output_feedback.check.cases", kOptional, nullptr, [&](const Entry& e) { of.check.cases = rd.integer(e); }},
      {"output_feedback.check.worst_radius", kOptional, &kRadius,
       [&](const Entry& e) { of.check.worst_radius = rd.scalar(e); }},
      {"output_feedback.check.worst_late_error", kOptional, &kAngle,
       [&](const Entry& e) { of.check.worst_late_error = rd.scalar(e); }},
      {"output_feedback.check.delay", kOptional, &kBlendTime, [&](const Entry& e) { of.check.delay = rd.scalar(e); }},
      {"output_feedback.check.relative_uncertainty", kOptional, &kFraction,
       [&](const Entry& e) { of.check.relative_uncertainty = rd.scalar(e); }},
      {"output_feedback.check.tip_mass_range", kOptional, &kPayload,
       [&](const Entry& e) {
         rd.count(e, 2);
         of.check.tip_mass_min = rd.number(e, 0);
         of.check.tip_mass_max = rd.number(e, 1);
       }},
  };

  std::map<std::string, int> seen;  // key -> first line
  std::vector<std::pair<double, std::string>> extremes;  // decades from 1, "key (value)"
  const auto note_extreme = [&](const Entry& e, double v) {
    if (v != 1.0) extremes.emplace_back(std::fabs(std::log10(std::fabs(v))), "'" + e.key + "' (" + fmt(v) + ")");
  };
  for (const Entry& e : entries) {
    const auto [it, inserted] = seen.emplace(e.key, e.line);
    if (!inserted) rd.fail(e, "repeated (first set on line " + std::to_string(it->second) + ")");
    if (e.key == "end") rd.fail(e, "the end marker must be the last line of the file");
    if (rd.failed()) return c;
    if (e.key.rfind("trajectory.", 0) == 0) {
      const std::string field = e.key.substr(11);
      bool known = false;
      for (const auto& kind : trajectory_fields_by_kind()) known = known || trajectory_field(kind.first, field);
      if (!known) {
        rd.fail(e, "unknown key");
        return c;
      }
      traj.fields[field] = &e;
      continue;
    }
    const auto k = std::find_if(keys.begin(), keys.end(), [&](const Key& key) { return e.key == key.name; });
    if (k == keys.end()) {
      rd.fail(e.line, printable(e.key), "unknown key");
      return c;
    }
    if (k->range) note_extreme(e, rd.check_range(e, *k->range));
    if (rd.failed()) return c;
    k->read(e);
    if (rd.failed()) return c;
  }

  // Required keys: those a flight build must not take from defaults.
  std::string missing;
  for (const Key& k : keys) {
    if (k.need && k.need(c) && !seen.count(k.name)) missing += std::string(missing.empty() ? "" : ", ") + k.name;
  }
  if (!missing.empty()) {
    rd.fail_file("missing required key(s): " + missing +
                 " (a flight configuration states the controller kind, gains, sizes and nominal model; what "
                 "use_rbf = true and hybrid.enabled = true need is required with them)");
    return c;
  }

  // Sizes that depend on other keys.
  if (e_damping) {
    rd.count(*e_damping, static_cast<std::size_t>(p.n_modes));  // one ratio per mode
    p.damping_ratio.fill(0.0);
    if (rd.failed()) return c;
    for (std::size_t i = 0; i < e_damping->tokens.size(); ++i) p.damping_ratio[i] = rd.number(*e_damping, i);
  }
  const std::size_t n_in = r.input_indices.size();
  const std::size_t nodes = static_cast<std::size_t>(r.n_nodes);
  if (e_offset) rd.count(*e_offset, n_in);
  if (e_scale) rd.count(*e_scale, n_in);
  if (e_centres) rd.count(*e_centres, nodes * n_in);
  if (e_widths) rd.count(*e_widths, nodes);
  if (e_weights && !r.initial_weights.empty()) rd.count(*e_weights, nodes * kNumRigid);
  // A schedule needs both axes: one alone is refused here, not counted as a single node.
  const auto schedule_nodes = [&](const char* part, const std::vector<double>& ax1, const std::vector<double>& ax2,
                                  const Entry* gain) -> std::size_t {
    if (ax1.empty() != ax2.empty()) {
      const std::string key = std::string(part) + (ax1.empty() ? ".schedule_theta1" : ".schedule_theta2");
      rd.fail(gain ? gain->line : 0, key,
              "missing: " + std::string(part) + ".schedule_theta1 and " + part +
                  ".schedule_theta2 come together (a gain schedule is a grid over both joint angles)");
    }
    return ax1.empty() ? 1 : ax1.size() * ax2.size();
  };
  const auto unchecked_nodes = [](const std::vector<double>& ax1, const std::vector<double>& ax2) {
    return ax1.empty() || ax2.empty() ? std::size_t{1} : ax1.size() * ax2.size();
  };
  if (e_kf && !c.hybrid.K_F.empty()) {
    const std::size_t grid = c.hybrid.enabled
                                 ? schedule_nodes("hybrid", c.hybrid.schedule_theta1, c.hybrid.schedule_theta2, e_kf)
                                 : unchecked_nodes(c.hybrid.schedule_theta1, c.hybrid.schedule_theta2);
    if (!rd.failed()) rd.count(*e_kf, grid * kNumRigid * (2 * static_cast<std::size_t>(p.n_modes) + 2 * kNumRigid));
  }
  if (e_observer_k) {
    const std::size_t grid = c.structure == ControlStructure::kObserverLqr
                                 ? schedule_nodes("observer_lqr", o.schedule_theta1, o.schedule_theta2, e_observer_k)
                                 : unchecked_nodes(o.schedule_theta1, o.schedule_theta2);
    if (!rd.failed()) {
      rd.count(*e_observer_k, grid * kNumRigid * (2 * static_cast<std::size_t>(p.n_modes) + 3 * kNumRigid));
    }
  }
  if (rd.failed()) return c;
  if (e_indices) {
    const int n_features = rbf_feature_count(p.n_modes);
    for (std::size_t i = 0; i < n_in; ++i) {
      if (r.input_indices[i] < 0 || r.input_indices[i] >= n_features) {
        rd.fail(*e_indices, "index " + std::to_string(r.input_indices[i]) + " is outside the feature vector 0.." +
                                std::to_string(n_features - 1) + " (15 + 2 n_modes features)");
      }
    }
  }
  for (int axis = 0; axis < 2; ++axis) {
    if (!e_region[axis]) continue;
    const Entry& e = *e_region[axis];
    rd.count(e, 2);
    const double lo = rd.number(e, 0), hi = rd.number(e, 1);
    if (!(lo <= hi)) rd.fail(e, "the region's minimum must not exceed its maximum");
    double* region = axis == 0 ? of.region_theta1 : of.region_theta2;
    region[0] = lo;
    region[1] = hi;
  }
  if (rd.failed()) return c;
  c.trajectory = build_trajectory(rd, traj);
  if (rd.failed()) return c;

  // A config that loads is a config that runs: it builds, and its first evaluation is finite.
  const std::string params_error = validation_error(p);
  if (!params_error.empty()) {
    rd.fail_file("invalid nominal parameters: " + params_error);
    return c;
  }
  std::optional<Controller> check;
  char why[512];
  if (Controller::create(c, p.n_modes, check, why, sizeof why) != Status::kOk) {
    rd.fail_file(std::string("invalid configuration: ") + why);
    return c;
  }
  const Status first = first_evaluation(*check, c.trajectory);
  if (first != Status::kOk) {
    std::sort(extremes.begin(), extremes.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    std::string suspects;
    for (std::size_t i = 0; i < std::min<std::size_t>(3, extremes.size()); ++i) {
      suspects += (i ? ", " : "") + extremes[i].second;
    }
    if (first == Status::kImplausibleMeasurement) {
      rd.fail_file("the trajectory's t = 0 state (and 0.01 rad, 0.01 rad/s, 1 mm beside it) is outside the "
                   "safety.*_bound plausibility bounds: they would refuse every sample");
    } else {
      rd.fail_file(std::string("the controller's first evaluation at the trajectory's t = 0 state is not finite (") +
                   to_string(first) + "): implausible value(s), the most extreme being " +
                   (suspects.empty() ? std::string("(none noted)") : suspects));
    }
    return c;
  }
  // Sense, beyond integrity: what the gains and the limits say about the arm they act on.
  if (std::string e = rigid_loop_error(c); !e.empty()) {
    rd.fail_file(e);
    return c;
  }
  if (std::string e = output_feedback_error(*check, c); !e.empty()) {
    rd.fail_file(e);
    return c;
  }
  if (std::string e = feed_forward_error(*check, c); !e.empty()) rd.fail_file(e);
  return c;
}

ControllerConfig loaded_or_refused(const ControllerConfig& c, const Reader& rd) {
  if (rd.failed()) detail::refuse(rd.error());
  return c;
}

Status outcome(const Reader& rd, const ControllerConfig& parsed, ControllerConfig& out, char* message,
               std::size_t capacity) noexcept {
  if (rd.failed()) {
    detail::copy_message(rd.error(), message, capacity);
    return Status::kBadConfig;
  }
  out = parsed;
  detail::copy_message("", message, capacity);
  return Status::kOk;
}

std::string read_file_bounded(const std::string& path, const Reader& rd) {
  // A FIFO or a device would block or never end: only a regular file is opened.
  struct stat info {};
  if (::stat(path.c_str(), &info) == 0 && !S_ISREG(info.st_mode)) {
    rd.fail_file("not a regular file (a directory, FIFO or device is never a controller configuration)");
    return {};
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    rd.fail_file("cannot open the controller configuration file");
    return {};
  }
  return read_bounded(in, rd);
}

}  // namespace

ControllerConfig parse_controller_config_text(std::string_view text, const std::string& source_name) {
  const Reader rd(source_name);
  return loaded_or_refused(parse_text(text, rd), rd);
}

ControllerConfig parse_controller_config(std::istream& in, const std::string& source_name) {
  const Reader rd(source_name);
  const std::string text = read_bounded(in, rd);
  if (rd.failed()) detail::refuse(rd.error());
  return parse_controller_config_text(text, source_name);
}

ControllerConfig load_controller_config(const std::string& path) {
  const Reader rd(path);
  const std::string text = read_file_bounded(path, rd);
  if (rd.failed()) detail::refuse(rd.error());
  return parse_controller_config_text(text, path);
}

Status read_controller_config_text(std::string_view text, const std::string& source_name, ControllerConfig& out,
                                   char* message, std::size_t capacity) noexcept {
  const Reader rd(source_name);
  const ControllerConfig parsed = parse_text(text, rd);
  return outcome(rd, parsed, out, message, capacity);
}

Status read_controller_config(const std::string& path, ControllerConfig& out, char* message,
                              std::size_t capacity) noexcept {
  const Reader rd(path);
  const std::string text = read_file_bounded(path, rd);
  const ControllerConfig parsed = rd.failed() ? ControllerConfig() : parse_text(text, rd);
  return outcome(rd, parsed, out, message, capacity);
}

void write_controller_config(const ControllerConfig& c, std::ostream& out) {
  std::ostringstream os;
  const PlantParams& p = c.nominal.params;
  const RbfConfig& r = c.rbf;
  put(os, "format", kControllerConfigFormat);
  os << "# flexspace controller configuration (docs/config-file.md)\n";
  os << "\n# Nominal model: D0 = mass_scale D_req(nominal), C0 = bias_scale C_req(nominal)\n";
  put(os, "nominal.m0", p.m0);
  put(os, "nominal.l0", p.l0);
  put(os, "nominal.J0", p.J0);
  put(os, "nominal.m1", p.m1);
  put(os, "nominal.l1", p.l1);
  put(os, "nominal.a1", p.a1);
  put(os, "nominal.J1", p.J1);
  put(os, "nominal.l2", p.l2);
  put(os, "nominal.rho", p.rho);
  put(os, "nominal.EI", p.EI);
  put(os, "nominal.n_modes", std::to_string(p.n_modes));
  put(os, "nominal.shapes", shape_name(p.shapes));
  {
    const int n = std::max(0, std::min(p.n_modes, kMaxModes));
    std::vector<double> zeta(p.damping_ratio.begin(), p.damping_ratio.begin() + n);
    put_rows(os, "nominal.damping_ratio", zeta, 0);
  }
  // Written only when set, so that a file of the paper's arm reads as it always did.
  const PlantParams paper_arm;
  if (p.rotor_inertia != paper_arm.rotor_inertia) {
    put_rows(os, "nominal.rotor_inertia", {p.rotor_inertia[0], p.rotor_inertia[1]}, 0);
  }
  if (p.gear_ratio != paper_arm.gear_ratio) put_rows(os, "nominal.gear_ratio", {p.gear_ratio[0], p.gear_ratio[1]}, 0);
  if (p.tip_mass != paper_arm.tip_mass) put(os, "nominal.tip_mass", p.tip_mass);
  if (p.tip_inertia != paper_arm.tip_inertia) put(os, "nominal.tip_inertia", p.tip_inertia);
  put(os, "nominal.mass_scale", c.nominal.mass_scale);
  put(os, "nominal.bias_scale", c.nominal.bias_scale);

  os << "\n# Desired trajectory\n";
  const DesiredTrajectory& t = c.trajectory;
  if (is_paper_trajectory(t)) {
    put(os, "trajectory", "paper");
  } else {
    switch (t.kind()) {
      case TrajectoryKind::kSinusoid:
        put(os, "trajectory", "sinusoid");
        put(os, "trajectory.offset", t.sinusoid_spec().offset);
        put(os, "trajectory.amplitude", t.sinusoid_spec().amplitude);
        put(os, "trajectory.angular_frequency", t.sinusoid_spec().angular_frequency);
        put(os, "trajectory.phase", t.sinusoid_spec().phase);
        break;
      case TrajectoryKind::kConstant:
        put(os, "trajectory", "constant");
        put(os, "trajectory.position", t.constant_position());
        break;
      case TrajectoryKind::kQuintic:
        put(os, "trajectory", "quintic");
        put(os, "trajectory.start", t.quintic_spec().start);
        put(os, "trajectory.goal", t.quintic_spec().goal);
        put(os, "trajectory.t_start", t.quintic_spec().t_start);
        put(os, "trajectory.duration", t.quintic_spec().duration);
        break;
      case TrajectoryKind::kTable: {
        const TableSpec& s = t.table_spec();
        put(os, "trajectory", "table");
        put_rows(os, "trajectory.time", s.time, 0);
        const auto flat = [](const std::vector<Vector3>& rows) {
          std::vector<double> v;
          v.reserve(3 * rows.size());
          for (const Vector3& x : rows) v.insert(v.end(), {x(0), x(1), x(2)});
          return v;
        };
        put_rows(os, "trajectory.table_position", flat(s.position), 3);
        put_rows(os, "trajectory.table_velocity", flat(s.velocity), 3);
        put_rows(os, "trajectory.table_acceleration", flat(s.acceleration), 3);
        break;
      }
    }
  }

  os << "\n# Computed torque gains (diagonal)\n";
  put(os, "kp", c.kp);
  put(os, "kv", c.kv);

  os << "\n# RBF compensation: centres are n_nodes rows of len(input_indices) scaled inputs\n";
  put(os, "use_rbf", c.use_rbf ? "true" : "false");
  put(os, "rbf.n_nodes", std::to_string(r.n_nodes));
  put_ints(os, "rbf.input_indices", r.input_indices);
  put_rows(os, "rbf.input_offset", r.input_offset, 0);
  put_rows(os, "rbf.input_scale", r.input_scale, 0);
  put_rows(os, "rbf.centres", r.centres, r.input_indices.empty() ? 0 : r.input_indices.size());
  put_rows(os, "rbf.widths", r.widths, 0);
  put(os, "rbf.gamma", r.gamma);
  put_rows(os, "rbf.P", r.P, 6);
  put(os, "rbf.bound", bound_name(r.bound));
  put(os, "rbf.max_weight_norm", r.max_weight_norm);
  put(os, "rbf.sigma", r.sigma);
  if (r.normalized_update) put(os, "rbf.normalized_update", "true");
  put_rows(os, "rbf.initial_weights", r.initial_weights, kNumRigid);

  os << "\n# Hybrid trajectory: e_h'' + a e_h' + b e_h = F, F = -K_F z, z = (eta, e, eta', e')\n";
  put(os, "hybrid.enabled", c.hybrid.enabled ? "true" : "false");
  put(os, "hybrid.a", c.hybrid.a);
  put(os, "hybrid.b", c.hybrid.b);
  if (!c.hybrid.schedule_theta1.empty()) {
    os << "# gain schedule over (th1, th2): one K_F per grid node, th1 index major\n";
    put_rows(os, "hybrid.schedule_theta1", c.hybrid.schedule_theta1, 0);
    put_rows(os, "hybrid.schedule_theta2", c.hybrid.schedule_theta2, 0);
  }
  const std::size_t m = c.hybrid.K_F.empty() ? 1 : 2 * static_cast<std::size_t>(c.nominal.params.n_modes) + 2 * kNumRigid;
  put_rows(os, "hybrid.K_F", c.hybrid.K_F, m);

  os << "\n# Structure: paper (the law above) or observer_lqr (sampled-data flight structure)\n";
  const bool observer = c.structure == ControlStructure::kObserverLqr;
  put(os, "structure", observer                                             ? "observer_lqr"
                       : c.structure == ControlStructure::kOutputFeedback ? "output_feedback"
                                                                          : "paper");
  put(os, "start_blend", c.start_blend.time);
  if (observer) {
    const ObserverLqrConfig& o = c.observer_lqr;
    os << "# disturbance observer + discrete integral LQR, u = r'' - K x, x = (xi, e, eta, e', eta')\n";
    put(os, "observer_lqr.period", o.period);
    put(os, "observer_lqr.observer_gain", o.observer_gain);
    put(os, "observer_lqr.prediction",
        o.prediction == ObserverLqrConfig::Prediction::kCommanded ? "commanded" : "nominal_now");
    if (!o.schedule_theta1.empty()) {
      os << "# gain schedule over (th1, th2): one K per grid node, th1 index major\n";
      put_rows(os, "observer_lqr.schedule_theta1", o.schedule_theta1, 0);
      put_rows(os, "observer_lqr.schedule_theta2", o.schedule_theta2, 0);
    }
    put_rows(os, "observer_lqr.K", o.K, 2 * static_cast<std::size_t>(c.nominal.params.n_modes) + 3 * kNumRigid);
  }
  // The safety layer: only what differs from "no bound", so a file without one reads back as it was.
  const SafetyConfig& g = c.safety;
  const SafetyConfig none;
  std::ostringstream safety;
  if (g.time_tolerance != none.time_tolerance) put(safety, "safety.time_tolerance", g.time_tolerance);
  const std::pair<const char*, const Vector3&> vectors[] = {
      {"safety.angle_bound", g.angle_bound}, {"safety.rate_bound", g.rate_bound}, {"safety.torque_limit", g.torque_limit}};
  for (const auto& [key, v] : vectors) {
    if (v.minCoeff() < SafetyConfig::kNone) put(safety, key, v);
  }
  const std::pair<const char*, double> scalars[] = {{"safety.modal_bound", g.modal_bound},
                                                    {"safety.modal_rate_bound", g.modal_rate_bound},
                                                    {"safety.tracking_error", g.tracking_error},
                                                    {"safety.diverged_error", g.diverged_error},
                                                    {"safety.diverged_torque", g.diverged_torque}};
  for (const auto& [key, v] : scalars) {
    if (v < SafetyConfig::kNone) put(safety, key, v);
  }
  if (g.t_settle != none.t_settle) put(safety, "safety.t_settle", g.t_settle);
  if (!safety.str().empty()) {
    os << "\n# Safety layer of step(): plausibility bounds, torque limit, tracking monitor (absent: none)\n"
       << safety.str();
  }
  if (c.structure == ControlStructure::kOutputFeedback) {
    const OutputFeedbackConfig& of = c.output_feedback;
    const std::size_t ns = 2 * (kNumRigid + static_cast<std::size_t>(c.nominal.params.n_modes));
    os << "# Kalman filter on (th - r, th' - r', gauge curvatures) + integral LQR on torque + inverse-dynamics\n"
          "# feed-forward (output_feedback.hpp); matrices row-major\n";
    put(os, "output_feedback.period", of.period);
    put_rows(os, "output_feedback.gauges", of.gauges, 0);
    if (of.torque_limit.allFinite()) put(os, "output_feedback.torque_limit", of.torque_limit);
    if (of.torque_rate_limit.allFinite()) put(os, "output_feedback.torque_rate_limit", of.torque_rate_limit);
    os << "# the workspace region (th1, th2) [rad] the fixed gains were checked over\n";
    put(os, "output_feedback.region_theta1", fmt(of.region_theta1[0]) + " " + fmt(of.region_theta1[1]));
    put(os, "output_feedback.region_theta2", fmt(of.region_theta2[0]) + " " + fmt(of.region_theta2[1]));
    if (std::isfinite(of.design_point[0]) && std::isfinite(of.design_point[1])) {
      os << "# (th1, th2) [rad] where the model was linearized for Ad, Bd, Bf\n";
      put(os, "output_feedback.design_point", fmt(of.design_point[0]) + " " + fmt(of.design_point[1]));
    }
    put_rows(os, "output_feedback.Ad", of.Ad, ns);
    put_rows(os, "output_feedback.Bd", of.Bd, kNumRigid);
    put_rows(os, "output_feedback.Bf", of.Bf, static_cast<std::size_t>(c.nominal.params.n_modes));
    put_rows(os, "output_feedback.L", of.L, 2 * kNumRigid + of.gauges.size());
    put_rows(os, "output_feedback.K", of.K, ns + 2 * kNumRigid);
    const OutputFeedbackCheckRecord& k = of.check;
    if (k.plant_n_modes > 0) {
      os << "# what the design was checked against (plant modes, plants, worst radius and late error, delay, set)\n";
      put(os, "output_feedback.check.plant_n_modes", std::to_string(k.plant_n_modes));
      put(os, "output_feedback.check.cases", std::to_string(k.cases));
      if (std::isfinite(k.worst_radius)) put(os, "output_feedback.check.worst_radius", k.worst_radius);
      if (std::isfinite(k.worst_late_error)) put(os, "output_feedback.check.worst_late_error", k.worst_late_error);
      put(os, "output_feedback.check.delay", k.delay);
      put(os, "output_feedback.check.relative_uncertainty", k.relative_uncertainty);
      put(os, "output_feedback.check.tip_mass_range", fmt(k.tip_mass_min) + " " + fmt(k.tip_mass_max));
    }
  }
  os << "\n";
  const std::string content = os.str();
  out << content << controller_config_end_line(content);
}

void save_controller_config(const ControllerConfig& config, const std::string& path) {
  std::ostringstream os;
  write_controller_config(config, os);
  const std::string text = os.str();
  // A temporary file of our own beside the target (created exclusively: two writers never share
  // one), then rename: a reader sees the old file or a new one, never a mix.
  std::string tmp;
  std::FILE* out = nullptr;
  static std::atomic<unsigned> counter{0};
  for (int attempt = 0; attempt < 100 && out == nullptr; ++attempt) {
    tmp = path + ".tmp." + std::to_string(static_cast<long>(::getpid())) + "." +
          std::to_string(counter.fetch_add(1, std::memory_order_relaxed));
    out = std::fopen(tmp.c_str(), "wbx");  // C11 exclusive mode: fails if the name exists
  }
  if (out == nullptr) detail::refuse(path + ": cannot create a temporary file '" + tmp + "' beside it");
  const bool written = std::fwrite(text.data(), 1, text.size(), out) == text.size();
  if (std::fclose(out) != 0 || !written) {
    std::remove(tmp.c_str());
    detail::refuse(path + ": write failed (disk full?)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    detail::refuse(path + ": cannot replace the file (rename from '" + tmp + "' failed)");
  }
}

std::string summarize_controller_config(const ControllerConfig& c) {
  std::ostringstream os;
  const auto v3 = [](const Vector3& v) { return "(" + fmt(v(0)) + "," + fmt(v(1)) + "," + fmt(v(2)) + ")"; };
  os << "structure="
     << (c.structure == ControlStructure::kObserverLqr      ? "observer_lqr"
         : c.structure == ControlStructure::kOutputFeedback ? "output_feedback"
                                                            : "paper");
  if (c.structure == ControlStructure::kOutputFeedback) {
    os << "(period=" << fmt(c.output_feedback.period) << ", gauges=" << c.output_feedback.gauges.size()
       << ", checked on plant n=" << c.output_feedback.check.plant_n_modes << ")";
  }
  if (c.structure == ControlStructure::kObserverLqr) {
    const std::size_t nodes = c.observer_lqr.schedule_theta1.empty()
                                  ? 1
                                  : c.observer_lqr.schedule_theta1.size() * c.observer_lqr.schedule_theta2.size();
    os << "(period=" << fmt(c.observer_lqr.period) << ", observer_gain=" << fmt(c.observer_lqr.observer_gain)
       << ", nodes=" << nodes << ")";
  }
  os << " start_blend=" << fmt(c.start_blend.time) << " n_modes=" << c.nominal.params.n_modes
     << " trajectory=" << (is_paper_trajectory(c.trajectory) ? "paper" : c.trajectory.kind_name())
     << " kp=" << v3(c.kp) << " kv=" << v3(c.kv) << " nominal_scales=" << fmt(c.nominal.mass_scale) << "/"
     << fmt(c.nominal.bias_scale);
  if (c.use_rbf) {
    os << " rbf=on(" << c.rbf.n_nodes << " nodes x " << c.rbf.input_indices.size()
       << " inputs, gamma=" << fmt(c.rbf.gamma) << ", bound=" << bound_name(c.rbf.bound) << ")";
  } else {
    os << " rbf=off";
  }
  if (c.hybrid.enabled) {
    os << " hybrid=on(a=" << v3(c.hybrid.a) << ", b=" << v3(c.hybrid.b) << ", K_F 3x"
       << c.hybrid.K_F.size() / kNumRigid << ")";
  } else {
    os << " hybrid=off";
  }
  return os.str();
}

}  // namespace flexspace
