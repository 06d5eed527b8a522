// Controller configuration file: reader and writer. Format: docs/config-file.md.
#include "flexspace/control/config_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <functional>
#include <istream>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace flexspace {

namespace {

// ---------------------------------------------------------------------------------------------
// Lexing: lines -> entries (key, value tokens, line number)

struct Entry {
  std::string key;
  std::vector<std::string> tokens;
  int line = 0;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  std::string tok;
  while (is >> tok) out.push_back(tok);
  return out;
}

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& what) const {
    std::ostringstream os;
    os << source_ << ":" << line << ": ";
    if (!key.empty()) os << "key '" << key << "': ";
    os << what;
    throw std::invalid_argument(os.str());
  }
  [[noreturn]] void fail(const Entry& e, const std::string& what) const { fail(e.line, e.key, what); }
  [[noreturn]] void fail_file(const std::string& what) const {
    throw std::invalid_argument(source_ + ": " + what);
  }

  std::vector<Entry> lex(std::istream& in) const {
    std::vector<Entry> entries;
    std::string raw;
    int line_no = 0;
    while (std::getline(in, raw)) {
      ++line_no;
      const int first_line = line_no;
      std::string text = strip_comment(raw);
      // A trailing backslash continues the value on the next line.
      while (!trim(text).empty() && trim(text).back() == '\\') {
        text = trim(text);
        text.pop_back();
        std::string next;
        if (!std::getline(in, next)) fail(first_line, "", "the file ends after a continuation backslash");
        ++line_no;
        text += ' ';
        text += strip_comment(next);
      }
      text = trim(text);
      if (text.empty()) continue;
      const auto eq = text.find('=');
      if (eq == std::string::npos) fail(first_line, "", "expected 'key = value', got '" + text + "'");
      Entry e;
      e.key = trim(text.substr(0, eq));
      e.line = first_line;
      if (e.key.empty()) fail(first_line, "", "missing key before '='");
      if (e.key.find_first_of(" \t") != std::string::npos) fail(first_line, e.key, "a key has no spaces");
      e.tokens = split_ws(text.substr(eq + 1));
      entries.push_back(std::move(e));
    }
    if (in.bad()) fail_file("read error");
    return entries;
  }

  // --- value conversions -------------------------------------------------------------------
  double number(const Entry& e, std::size_t i) const {
    const std::string& t = e.tokens[i];
    const char* b = t.data();
    const char* end = t.data() + t.size();
    if (b != end && *b == '+') ++b;
    double v = 0.0;
    const auto r = std::from_chars(b, end, v);
    if (r.ec != std::errc() || r.ptr != end) {
      fail(e, "value #" + std::to_string(i + 1) + " '" + t + "' is not a number");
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
    const std::string& t = e.tokens[i];
    int v = 0;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    if (r.ec != std::errc() || r.ptr != t.data() + t.size()) {
      fail(e, "value #" + std::to_string(i + 1) + " '" + t + "' is not an integer");
    }
    return v;
  }
  int integer(const Entry& e) const {
    count(e, 1);
    return integer(e, 0);
  }
  bool boolean(const Entry& e) const {
    count(e, 1);
    const std::string& t = e.tokens[0];
    if (t == "true" || t == "1") return true;
    if (t == "false" || t == "0") return false;
    fail(e, "'" + t + "' is not a boolean (true or false)");
  }
  const std::string& word(const Entry& e, std::initializer_list<const char*> choices) const {
    count(e, 1);
    for (const char* c : choices)
      if (e.tokens[0] == c) return e.tokens[0];
    std::string list;
    for (const char* c : choices) list += std::string(list.empty() ? "" : ", ") + c;
    fail(e, "'" + e.tokens[0] + "' is not one of: " + list);
  }

 private:
  static std::string strip_comment(const std::string& s) {
    const auto h = s.find('#');
    return h == std::string::npos ? s : s.substr(0, h);
  }
  std::string source_;
};

// Trajectory fields as read (the kind decides which are allowed).
struct TrajectoryFields {
  const Entry* kind = nullptr;
  std::map<std::string, const Entry*> fields;  // "offset" -> entry
};

const std::map<std::string, std::set<std::string>>& trajectory_fields_by_kind() {
  static const std::map<std::string, std::set<std::string>> m = {
      {"paper", {}},
      {"sinusoid", {"offset", "amplitude", "angular_frequency", "phase"}},
      {"constant", {"position"}},
      {"quintic", {"start", "goal", "t_start", "duration"}},
      {"table", {"time", "table_position", "table_velocity", "table_acceleration"}},
  };
  return m;
}

DesiredTrajectory build_trajectory(const Reader& rd, const TrajectoryFields& tf) {
  const std::string kind = tf.kind ? tf.kind->tokens[0] : std::string("paper");
  const auto& allowed = trajectory_fields_by_kind().at(kind);
  for (const auto& [name, entry] : tf.fields) {
    if (!allowed.count(name)) rd.fail(*entry, "not used by trajectory = " + kind);
  }
  const auto get = [&](const char* name) -> const Entry* {
    const auto it = tf.fields.find(name);
    return it == tf.fields.end() ? nullptr : it->second;
  };
  const auto required = [&](const char* name) -> const Entry& {
    const Entry* e = get(name);
    if (!e) rd.fail(tf.kind->line, "trajectory", std::string("trajectory = ") + kind + " needs trajectory." + name);
    return *e;
  };
  const int line = tf.kind ? tf.kind->line : 0;
  try {
    if (kind == "paper") return DesiredTrajectory::paper();
    if (kind == "sinusoid") {
      SinusoidSpec s;
      if (const Entry* e = get("offset")) s.offset = rd.vector3(*e);
      s.amplitude = rd.vector3(required("amplitude"));
      s.angular_frequency = rd.vector3(required("angular_frequency"));
      if (const Entry* e = get("phase")) s.phase = rd.vector3(*e);
      return DesiredTrajectory::sinusoid(s);
    }
    if (kind == "constant") return DesiredTrajectory::constant(rd.vector3(required("position")));
    if (kind == "quintic") {
      QuinticSpec s;
      s.start = rd.vector3(required("start"));
      s.goal = rd.vector3(required("goal"));
      if (const Entry* e = get("t_start")) s.t_start = rd.scalar(*e);
      if (const Entry* e = get("duration")) s.duration = rd.scalar(*e);
      return DesiredTrajectory::quintic(s);
    }
    // table: time has N knots, the three others 3N numbers (one row of 3 per knot).
    TableSpec s;
    s.time = rd.numbers(required("time"));
    const auto rows = [&](const char* name, std::vector<Vector3>& out) {
      const Entry& e = required(name);
      rd.count(e, 3 * s.time.size());
      const std::vector<double> v = rd.numbers(e);
      out.resize(s.time.size());
      for (std::size_t k = 0; k < s.time.size(); ++k) out[k] = Vector3(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
    };
    rows("table_position", s.position);
    rows("table_velocity", s.velocity);
    rows("table_acceleration", s.acceleration);
    return DesiredTrajectory::table(s);
  } catch (const std::invalid_argument& ex) {
    const std::string what = ex.what();
    // Our own messages already carry "<source>:<line>:"; the factories' do not.
    if (line > 0 && what.find(": key '") == std::string::npos) rd.fail(line, "trajectory", what);
    throw;
  }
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

ControllerConfig parse_controller_config(std::istream& in, const std::string& source_name) {
  const Reader rd(source_name);
  const std::vector<Entry> entries = rd.lex(in);

  ControllerConfig c;
  PlantParams& p = c.nominal.params;
  RbfConfig& r = c.rbf;
  TrajectoryFields traj;
  // Entries whose size depends on other keys, checked once everything is read.
  const Entry *e_centres = nullptr, *e_widths = nullptr, *e_offset = nullptr, *e_scale = nullptr,
              *e_weights = nullptr, *e_kf = nullptr, *e_indices = nullptr, *e_damping = nullptr;

  using Handler = std::function<void(const Entry&)>;
  const auto plant_param = [&](double PlantParams::*field) {
    return [&rd, &p, field](const Entry& e) { p.*field = rd.scalar(e); };
  };
  const std::map<std::string, Handler> handlers = {
      {"format",
       [&](const Entry& e) {
         std::string v;
         for (const auto& t : e.tokens) v += (v.empty() ? "" : " ") + t;
         if (v != kControllerConfigFormat) {
           rd.fail(e, "unsupported format '" + v + "' (this reader understands '" + kControllerConfigFormat + "')");
         }
       }},
      {"nominal.m0", plant_param(&PlantParams::m0)},
      {"nominal.l0", plant_param(&PlantParams::l0)},
      {"nominal.J0", plant_param(&PlantParams::J0)},
      {"nominal.m1", plant_param(&PlantParams::m1)},
      {"nominal.l1", plant_param(&PlantParams::l1)},
      {"nominal.a1", plant_param(&PlantParams::a1)},
      {"nominal.J1", plant_param(&PlantParams::J1)},
      {"nominal.l2", plant_param(&PlantParams::l2)},
      {"nominal.rho", plant_param(&PlantParams::rho)},
      {"nominal.EI", plant_param(&PlantParams::EI)},
      {"nominal.n_modes",
       [&](const Entry& e) {
         p.n_modes = rd.integer(e);
         if (p.n_modes < 1 || p.n_modes > kMaxModes) {
           rd.fail(e, "n_modes = " + std::to_string(p.n_modes) + " must be in 1.." + std::to_string(kMaxModes));
         }
       }},
      {"nominal.shapes",
       [&](const Entry& e) {
         p.shapes = rd.word(e, {"cantilever", "polynomial"}) == "polynomial" ? ShapeFamily::kPolynomial
                                                                            : ShapeFamily::kCantilever;
       }},
      {"nominal.damping_ratio", [&](const Entry& e) { e_damping = &e; }},
      {"nominal.mass_scale", [&](const Entry& e) { c.nominal.mass_scale = rd.scalar(e); }},
      {"nominal.bias_scale", [&](const Entry& e) { c.nominal.bias_scale = rd.scalar(e); }},
      {"trajectory",
       [&](const Entry& e) {
         rd.word(e, {"paper", "sinusoid", "constant", "quintic", "table"});
         traj.kind = &e;
       }},
      {"kp", [&](const Entry& e) { c.kp = rd.vector3(e); }},
      {"kv", [&](const Entry& e) { c.kv = rd.vector3(e); }},
      {"use_rbf", [&](const Entry& e) { c.use_rbf = rd.boolean(e); }},
      {"rbf.n_nodes",
       [&](const Entry& e) {
         r.n_nodes = rd.integer(e);
         if (r.n_nodes < 0 || r.n_nodes > kMaxRbfNodes) {
           rd.fail(e, "n_nodes = " + std::to_string(r.n_nodes) + " must be in 0.." + std::to_string(kMaxRbfNodes));
         }
       }},
      {"rbf.input_indices",
       [&](const Entry& e) {
         e_indices = &e;
         r.input_indices.resize(e.tokens.size());
         for (std::size_t i = 0; i < e.tokens.size(); ++i) r.input_indices[i] = rd.integer(e, i);
       }},
      {"rbf.input_offset", [&](const Entry& e) {
         e_offset = &e;
         r.input_offset = rd.numbers(e);
       }},
      {"rbf.input_scale", [&](const Entry& e) {
         e_scale = &e;
         r.input_scale = rd.numbers(e);
       }},
      {"rbf.centres", [&](const Entry& e) {
         e_centres = &e;
         r.centres = rd.numbers(e);
       }},
      {"rbf.widths", [&](const Entry& e) {
         e_widths = &e;
         r.widths = rd.numbers(e);
       }},
      {"rbf.gamma", [&](const Entry& e) { r.gamma = rd.scalar(e); }},
      {"rbf.P",
       [&](const Entry& e) {
         if (!e.tokens.empty()) rd.count(e, 36);  // empty: not set (RBF off)
         r.P = rd.numbers(e);
       }},
      {"rbf.bound",
       [&](const Entry& e) {
         const std::string& w = rd.word(e, {"none", "projection", "sigma"});
         r.bound = w == "projection" ? WeightBound::kProjection
                   : w == "sigma"    ? WeightBound::kSigma
                                     : WeightBound::kNone;
       }},
      {"rbf.max_weight_norm", [&](const Entry& e) { r.max_weight_norm = rd.scalar(e); }},
      {"rbf.sigma", [&](const Entry& e) { r.sigma = rd.scalar(e); }},
      {"rbf.initial_weights", [&](const Entry& e) {
         e_weights = &e;
         r.initial_weights = rd.numbers(e);
       }},
      {"hybrid.enabled", [&](const Entry& e) { c.hybrid.enabled = rd.boolean(e); }},
      {"hybrid.a", [&](const Entry& e) { c.hybrid.a = rd.vector3(e); }},
      {"hybrid.b", [&](const Entry& e) { c.hybrid.b = rd.vector3(e); }},
      {"hybrid.K_F", [&](const Entry& e) {
         e_kf = &e;
         c.hybrid.K_F = rd.numbers(e);
       }},
      {"hybrid.schedule_theta1", [&](const Entry& e) { c.hybrid.schedule_theta1 = rd.numbers(e); }},
      {"hybrid.schedule_theta2", [&](const Entry& e) { c.hybrid.schedule_theta2 = rd.numbers(e); }},
  };

  std::map<std::string, int> seen;  // key -> first line
  for (const Entry& e : entries) {
    const auto [it, inserted] = seen.emplace(e.key, e.line);
    if (!inserted) rd.fail(e, "repeated (first set on line " + std::to_string(it->second) + ")");
    if (e.key.rfind("trajectory.", 0) == 0) {
      const std::string field = e.key.substr(11);
      bool known = false;
      for (const auto& [kind, fields] : trajectory_fields_by_kind()) known = known || fields.count(field) > 0;
      if (!known) rd.fail(e, "unknown key");
      traj.fields[field] = &e;
      continue;
    }
    const auto h = handlers.find(e.key);
    if (h == handlers.end()) rd.fail(e, "unknown key");
    h->second(e);
  }

  // Sizes that depend on other keys.
  if (e_damping) {
    rd.count(*e_damping, static_cast<std::size_t>(p.n_modes));  // one ratio per mode
    p.damping_ratio.fill(0.0);
    for (std::size_t i = 0; i < e_damping->tokens.size(); ++i) p.damping_ratio[i] = rd.number(*e_damping, i);
  }
  const std::size_t n_in = r.input_indices.size();
  const std::size_t nodes = static_cast<std::size_t>(r.n_nodes);
  if (e_offset) rd.count(*e_offset, n_in);
  if (e_scale) rd.count(*e_scale, n_in);
  if (e_centres) rd.count(*e_centres, nodes * n_in);
  if (e_widths) rd.count(*e_widths, nodes);
  if (e_weights && !r.initial_weights.empty()) rd.count(*e_weights, nodes * kNumRigid);
  if (e_kf && !c.hybrid.K_F.empty()) {
    const std::size_t nodes = c.hybrid.schedule_theta1.empty() || c.hybrid.schedule_theta2.empty()
                                  ? 1
                                  : c.hybrid.schedule_theta1.size() * c.hybrid.schedule_theta2.size();
    rd.count(*e_kf, nodes * kNumRigid * (2 * static_cast<std::size_t>(p.n_modes) + 2 * kNumRigid));
  }
  if (e_indices) {
    const int n_features = 3 * kNumRigid + 2 * p.n_modes;
    for (std::size_t i = 0; i < n_in; ++i) {
      if (r.input_indices[i] < 0 || r.input_indices[i] >= n_features) {
        rd.fail(*e_indices, "index " + std::to_string(r.input_indices[i]) + " is outside the feature vector 0.." +
                                std::to_string(n_features - 1) + " (9 + 2 n_modes features)");
      }
    }
  }
  c.trajectory = build_trajectory(rd, traj);

  // A config that loads is a config that runs.
  const std::string params_error = validation_error(p);
  if (!params_error.empty()) rd.fail_file("invalid nominal parameters: " + params_error);
  try {
    Controller check(c, p.n_modes);
    (void)check;
  } catch (const std::invalid_argument& ex) {
    rd.fail_file(std::string("invalid configuration: ") + ex.what());
  }
  return c;
}

ControllerConfig load_controller_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open the controller configuration file");
  return parse_controller_config(in, path);
}

void write_controller_config(const ControllerConfig& c, std::ostream& os) {
  const PlantParams& p = c.nominal.params;
  const RbfConfig& r = c.rbf;
  os << "# flexspace controller configuration (docs/config-file.md)\n";
  put(os, "format", kControllerConfigFormat);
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
  put(os, "nominal.mass_scale", c.nominal.mass_scale);
  put(os, "nominal.bias_scale", c.nominal.bias_scale);

  os << "\n# Desired trajectory\n";
  const DesiredTrajectory& t = c.trajectory;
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
}

void save_controller_config(const ControllerConfig& config, const std::string& path) {
  std::ostringstream os;
  write_controller_config(config, os);
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::invalid_argument(path + ": cannot open for writing");
  out << os.str();
  out.flush();
  if (!out) throw std::invalid_argument(path + ": write failed");
}

std::string summarize_controller_config(const ControllerConfig& c) {
  std::ostringstream os;
  const auto v3 = [](const Vector3& v) { return "(" + fmt(v(0)) + "," + fmt(v(1)) + "," + fmt(v(2)) + ")"; };
  os << "n_modes=" << c.nominal.params.n_modes << " trajectory=" << c.trajectory.kind_name()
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
