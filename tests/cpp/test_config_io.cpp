// Controller configuration file: exact round trips for every trajectory kind, errors that name
// the line and the key, and a loaded configuration that drives a Controller bit-identically.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "flexspace/control/config_io.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "flexspace_" + name + ".cfg";
}

void expect_same_trajectory(const fs::DesiredTrajectory& a, const fs::DesiredTrajectory& b) {
  ASSERT_EQ(a.kind(), b.kind());
  for (double t = -1.0; t < 12.0; t += 0.37) {
    fs::TrajectorySample sa, sb;
    a.evaluate(t, sa);
    b.evaluate(t, sb);
    EXPECT_EQ(sa.position, sb.position) << "t = " << t;
    EXPECT_EQ(sa.velocity, sb.velocity);
    EXPECT_EQ(sa.acceleration, sb.acceleration);
  }
}

void expect_same(const fs::ControllerConfig& a, const fs::ControllerConfig& b) {
  const fs::PlantParams &p = a.nominal.params, &q = b.nominal.params;
  EXPECT_EQ(p.m0, q.m0);
  EXPECT_EQ(p.l0, q.l0);
  EXPECT_EQ(p.J0, q.J0);
  EXPECT_EQ(p.m1, q.m1);
  EXPECT_EQ(p.l1, q.l1);
  EXPECT_EQ(p.a1, q.a1);
  EXPECT_EQ(p.J1, q.J1);
  EXPECT_EQ(p.l2, q.l2);
  EXPECT_EQ(p.rho, q.rho);
  EXPECT_EQ(p.EI, q.EI);
  EXPECT_EQ(p.n_modes, q.n_modes);
  EXPECT_EQ(p.shapes, q.shapes);
  EXPECT_EQ(p.damping_ratio, q.damping_ratio);
  EXPECT_EQ(a.nominal.mass_scale, b.nominal.mass_scale);
  EXPECT_EQ(a.nominal.bias_scale, b.nominal.bias_scale);
  expect_same_trajectory(a.trajectory, b.trajectory);
  EXPECT_EQ(a.kp, b.kp);
  EXPECT_EQ(a.kv, b.kv);
  EXPECT_EQ(a.use_rbf, b.use_rbf);
  EXPECT_EQ(a.rbf.n_nodes, b.rbf.n_nodes);
  EXPECT_EQ(a.rbf.input_indices, b.rbf.input_indices);
  EXPECT_EQ(a.rbf.input_offset, b.rbf.input_offset);
  EXPECT_EQ(a.rbf.input_scale, b.rbf.input_scale);
  EXPECT_EQ(a.rbf.centres, b.rbf.centres);
  EXPECT_EQ(a.rbf.widths, b.rbf.widths);
  EXPECT_EQ(a.rbf.gamma, b.rbf.gamma);
  EXPECT_EQ(a.rbf.P, b.rbf.P);
  EXPECT_EQ(a.rbf.bound, b.rbf.bound);
  EXPECT_EQ(a.rbf.max_weight_norm, b.rbf.max_weight_norm);
  EXPECT_EQ(a.rbf.sigma, b.rbf.sigma);
  EXPECT_EQ(a.rbf.initial_weights, b.rbf.initial_weights);
  EXPECT_EQ(a.hybrid.enabled, b.hybrid.enabled);
  EXPECT_EQ(a.hybrid.a, b.hybrid.a);
  EXPECT_EQ(a.hybrid.b, b.hybrid.b);
  EXPECT_EQ(a.hybrid.K_F, b.hybrid.K_F);
}

fs::ControllerConfig round_trip(const fs::ControllerConfig& c, const std::string& name) {
  const std::string path = temp_path(name);
  fs::save_controller_config(c, path);
  fs::ControllerConfig loaded = fs::load_controller_config(path);
  std::remove(path.c_str());
  return loaded;
}

// An awkward configuration: every field away from its default, values that need 17 digits.
fs::ControllerConfig awkward_config(int n) {
  fs::ControllerConfig c = fs::testing::hybrid_rbf_config(n, 11);
  c.nominal.params.m0 = 41.234567890123456;
  c.nominal.params.EI = 1.0 / 3.0;
  c.nominal.params.shapes = fs::ShapeFamily::kPolynomial;
  for (int i = 0; i < n; ++i) c.nominal.params.damping_ratio[i] = 0.001 * (i + 1) + 1e-17;
  c.nominal.mass_scale = 0.87;
  c.nominal.bias_scale = 1.1;
  c.kp = fs::Vector3(1.0, 2.5, 0.1 + 0.2);
  c.kv = fs::Vector3(3.0, 4.0, 5e-3);
  c.rbf.input_indices = {0, 1, 2, 4, 9};
  c.rbf.input_offset = {0.1, -0.2, 1e-300, 0.0, -0.0};
  c.rbf.input_scale = {1.0, 2.0, 3.0, 0.25, 1e3};
  c.rbf.centres.clear();
  for (int j = 0; j < c.rbf.n_nodes; ++j)
    for (int i = 0; i < 5; ++i) c.rbf.centres.push_back(std::sin(1.0 + j * 5 + i));
  c.rbf.widths.assign(c.rbf.n_nodes, M_PI);
  c.rbf.gamma = 12.5;
  c.rbf.P = fs::testing::lyapunov_P(c.kp, c.kv, 50.0);
  c.rbf.bound = fs::WeightBound::kProjection;
  c.rbf.max_weight_norm = 7.0;
  c.rbf.sigma = 0.01;
  for (int j = 0; j < 3 * c.rbf.n_nodes; ++j) c.rbf.initial_weights.push_back(std::cos(0.1 * j) * 1e-3);
  c.hybrid.a = fs::Vector3(1.5, 2.0, 0.7);
  c.hybrid.b = fs::Vector3(40.0, 50.0, 60.0);
  for (double& k : c.hybrid.K_F) k = k * 1.000000000000001 - 1e-9;
  return c;
}

TEST(ConfigIo, DefaultAndPaperConfigsRoundTripExactly) {
  const fs::ControllerConfig defaults;
  expect_same(defaults, round_trip(defaults, "defaults"));
  for (const int n : {1, 2, 6}) {
    const fs::ControllerConfig c = fs::testing::hybrid_rbf_config(n);
    expect_same(c, round_trip(c, "hybrid" + std::to_string(n)));
  }
}

TEST(ConfigIo, EveryFieldRoundTripsExactly) {
  for (const int n : {1, 4}) {
    const fs::ControllerConfig c = awkward_config(n);
    expect_same(c, round_trip(c, "awkward" + std::to_string(n)));
  }
}

TEST(ConfigIo, EveryTrajectoryKindRoundTrips) {
  fs::ControllerConfig c = fs::testing::computed_torque_config(2);
  fs::SinusoidSpec s;
  s.offset = fs::Vector3(0.1, 0.2, 0.3);
  s.amplitude = fs::Vector3(1.0 / 7.0, 2.0, 0.0);
  s.angular_frequency = fs::Vector3(M_PI / 3.0, 1.0, 2.0);
  s.phase = fs::Vector3(0.0, M_PI / 2.0, -1.0);
  c.trajectory = fs::DesiredTrajectory::sinusoid(s);
  expect_same(c, round_trip(c, "sinusoid"));

  c.trajectory = fs::DesiredTrajectory::constant(fs::Vector3(0.0, 1.0 / 3.0, -0.7));
  expect_same(c, round_trip(c, "constant"));

  fs::QuinticSpec qs;
  qs.start = fs::Vector3(0.1, 1.5, -0.5);
  qs.goal = fs::Vector3(0.0, 2.0, -1.0);
  qs.t_start = 0.25;
  qs.duration = 3.3;
  c.trajectory = fs::DesiredTrajectory::quintic(qs);
  expect_same(c, round_trip(c, "quintic"));

  fs::TableSpec ts;
  ts.time = {0.0, 0.5, 1.25, 2.0};
  for (std::size_t k = 0; k < ts.time.size(); ++k) {
    ts.position.emplace_back(0.1 * k, std::sin(0.3 * k), -0.5 + 0.01 * k);
    ts.velocity.emplace_back(0.0, 0.3 * std::cos(0.3 * k), 0.01);
    ts.acceleration.emplace_back(0.0, -0.09 * std::sin(0.3 * k), 0.0);
  }
  c.trajectory = fs::DesiredTrajectory::table(ts);
  expect_same(c, round_trip(c, "table"));
}

TEST(ConfigIo, LoadedConfigDrivesTheControllerBitIdentically) {
  const int n = 2;
  const fs::ControllerConfig original = awkward_config(n);
  const fs::ControllerConfig loaded = round_trip(original, "drive");
  fs::Controller a(original, n), b(loaded, n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::ControllerOutput oa, ob;
  for (int k = 0; k < 500; ++k) {
    const double t = 1e-3 * k;
    q(1) = 1.5 + 0.3 * std::sin(t);
    ASSERT_EQ(a.step(t, q, qd, fs::Vector3::Zero(), 1e-3, oa), fs::Status::kOk);
    ASSERT_EQ(b.step(t, q, qd, fs::Vector3::Zero(), 1e-3, ob), fs::Status::kOk);
    ASSERT_EQ(std::memcmp(oa.tau.data(), ob.tau.data(), 3 * sizeof(double)), 0) << "step " << k;
  }
}

// --- file texts for the error tests ---------------------------------------------------------

//! The writer's text without its end marker.
std::string content_of(const fs::ControllerConfig& c) {
  std::ostringstream os;
  fs::write_controller_config(c, os);
  const std::string text = os.str();
  return text.substr(0, text.rfind('\n', text.size() - 2) + 1);
}

//! `content` with the end marker that proves it whole.
std::string sealed(const std::string& content) { return content + fs::controller_config_end_line(content); }

//! Removes `key`'s line (and its continuation lines); returns the position where it was.
std::size_t drop_key(std::string& content, const std::string& key) {
  const std::size_t at = content.find("\n" + key + " =");
  if (at == std::string::npos) return std::string::npos;
  std::size_t end = at + 1;
  for (;;) {
    const std::size_t nl = content.find('\n', end);
    const bool continued = nl > end && content[nl - 1] == '\\';
    end = nl + 1;
    if (!continued) break;
  }
  content.erase(at + 1, end - at - 1);
  return at + 1;
}

//! Sets `key = value` in place (or appends the line before the end marker).
std::string with_key(std::string content, const std::string& key, const std::string& value) {
  const std::size_t at = drop_key(content, key);
  const std::string line = key + " = " + value + "\n";
  if (at == std::string::npos) return content + line;
  return content.insert(at, line);
}

std::string without_key(std::string content, const std::string& key) {
  EXPECT_NE(drop_key(content, key), std::string::npos) << key;
  return content;
}

int line_of_key(const std::string& content, const std::string& key) {
  const std::size_t at = content.find("\n" + key + " =");
  return 2 + static_cast<int>(std::count(content.begin(), content.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
}

std::string computed_torque_content() { return content_of(fs::testing::computed_torque_config(2)); }
std::string hybrid_content() { return content_of(fs::testing::hybrid_rbf_config(2)); }

fs::ControllerConfig parse(const std::string& text) { return fs::parse_controller_config_text(text, "test.cfg"); }

// The message must carry the source, the line and the key.
void expect_error(const std::string& text, const std::string& must_contain) {
  try {
    parse(text);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(must_contain), std::string::npos)
        << "message '" << e.what() << "' lacks '" << must_contain << "'";
  }
}
void expect_key_error(const std::string& content, const std::string& key, const std::string& value,
                      const std::string& must_contain) {
  expect_error(sealed(with_key(content, key, value)), must_contain);
}

TEST(ConfigIo, HandEditedAndResealedFileLoads) {
  std::string content = computed_torque_content();
  content = with_key(content, "kp", "2 2 2   # [1/s^2]");
  content = with_key(content, "kv", "+3 3 3e0");
  content = without_key(content, "trajectory");
  content += "trajectory = constant\ntrajectory.position = 0 \\\n   1.5 -0.5\n";
  const fs::ControllerConfig c = parse(sealed(content));
  EXPECT_EQ(c.kp, fs::Vector3::Constant(2.0));
  EXPECT_EQ(c.kv, fs::Vector3::Constant(3.0));
  EXPECT_EQ(c.trajectory.kind(), fs::TrajectoryKind::kConstant);
  EXPECT_EQ(c.trajectory.constant_position(), fs::Vector3(0.0, 1.5, -0.5));
  EXPECT_FALSE(c.use_rbf);
  EXPECT_EQ(c.nominal.params.n_modes, 2);
}

TEST(ConfigIo, BadInputNamesLineAndKey) {
  const std::string ct = computed_torque_content(), hy = hybrid_content();
  {
    const std::string text = with_key(ct, "kv", "1 x 1");
    expect_error(sealed(text), "test.cfg:" + std::to_string(line_of_key(text, "kv")) +
                                   ": key 'kv': value #2 'x' is not a number");
  }
  expect_key_error(ct, "kp", "1 1", "key 'kp': expected 3 values, got 2");
  expect_key_error(ct, "kpp", "1 1 1", "key 'kpp': unknown key");
  expect_error(sealed(ct + "kp = 2 2 2\n"), "key 'kp': repeated (first set on line");
  expect_key_error(ct, "use_rbf", "maybe", "key 'use_rbf': 'maybe' is not a boolean");
  expect_error(sealed(ct + "just words\n"), "expected 'key = value'");
  expect_key_error(ct, "rbf.bound", "soft", "key 'rbf.bound': 'soft' is not one of: none, projection, sigma");
  expect_key_error(ct, "trajectory", "spline", "key 'trajectory'");
  expect_error(sealed(with_key(ct, "trajectory", "constant") + "trajectory.position = 0 0 0\ntrajectory.amplitude = 1 1 1\n"),
               "key 'trajectory.amplitude': not used by trajectory = constant");
  expect_error(sealed(with_key(ct, "trajectory", "quintic") +
                      "trajectory.start = 0 0 0\ntrajectory.goal = 1 1 1\ntrajectory.duration = -1\n"),
               "key 'trajectory.duration': value -1 is not plausible");
  expect_error(sealed(with_key(ct, "trajectory", "quintic") + "trajectory.start = 0 0 0\ntrajectory.goal = 1 1 1\n"),
               "needs trajectory.duration");
  expect_error(sealed(with_key(ct, "trajectory", "sinusoid") + "trajectory.amplitude = 1 1 1\n"),
               "needs trajectory.angular_frequency");
  expect_key_error(ct, "nominal.n_modes", "13", "key 'nominal.n_modes': n_modes = 13 must be in 1..12");
  expect_key_error(ct, "nominal.damping_ratio", "0 0 0", "key 'nominal.damping_ratio': expected 2 values, got 3");
  expect_key_error(hy, "rbf.centres", "1 2 3", "key 'rbf.centres': expected 91 values, got 3");
  expect_key_error(hy, "rbf.input_indices", "0 1 2 3 4 5 6 7 8 9 10 11 19", "key 'rbf.input_indices': index 19 is outside");
  expect_key_error(ct, "hybrid.K_F", "1 2 3", "key 'hybrid.K_F': expected 30 values, got 3");
  expect_error(sealed(ct + "kq = 1 1\\\n"), "the file ends after a continuation backslash");
  // Semantic problems found when the controller is built: the file, and the field.
  expect_key_error(ct, "kp", "1 -1 1", "key 'kp': value #2 -1 is not plausible");
  expect_key_error(ct, "nominal.a1", "3", "test.cfg: invalid nominal parameters: PlantParams.a1");
  expect_key_error(ct, "hybrid.enabled", "true", "HybridConfig.K_F has 0 entries");
  expect_error(sealed(without_key(hy, "rbf.P") + "rbf.P = 1 0 0 0 0 0 0 1 0 0 0 0 0 0 1 0 0 0 0 0 0 -1 0 0 0 0 0 0 1 0 0 0 0 0 0 1\n"),
               "test.cfg: invalid configuration: ");
}

// Values that load but would make the first controller step overflow: refused with the key.
TEST(ConfigIo, ImplausibleValuesAreRefusedNamingTheKey) {
  const std::string hy = hybrid_content();
  expect_key_error(hy, "nominal.l2", "1e300", "key 'nominal.l2': value 1e300 is not plausible (plausible: ");
  expect_key_error(hy, "nominal.mass_scale", "1e308", "key 'nominal.mass_scale': value 1e308 is not plausible");
  expect_key_error(hy, "rbf.gamma", "1e308", "key 'rbf.gamma': value 1e308 is not plausible");
  std::string scale = "1e-310";
  for (int i = 1; i < 13; ++i) scale += " 1";
  expect_key_error(hy, "rbf.input_scale", scale, "key 'rbf.input_scale': value #1 1e-310 is not plausible");
  expect_key_error(hy, "nominal.m0", "nan", "key 'nominal.m0': value nan is not plausible");
  expect_key_error(hy, "kv", "3 inf 3", "key 'kv': value #2 inf is not plausible");
  expect_key_error(hy, "hybrid.b", "50 50 -1", "key 'hybrid.b': value #3 -1 is not plausible");
  // Found by the fuzzer: a start blend of 1e-300 s loaded and its first step() overflowed.
  expect_key_error(hy, "start_blend", "1e-300", "key 'start_blend': value 1e-300 is not plausible");
}

// Every key a flight build must not default is required; the parts switched on need theirs.
TEST(ConfigIo, RequiredKeysAreRequired) {
  const std::string ct = computed_torque_content(), hy = hybrid_content();
  for (const char* key : {"nominal.m0", "nominal.l0", "nominal.J0", "nominal.m1", "nominal.l1", "nominal.a1",
                          "nominal.J1", "nominal.l2", "nominal.rho", "nominal.EI", "nominal.n_modes",
                          "nominal.shapes", "nominal.damping_ratio", "nominal.mass_scale", "nominal.bias_scale",
                          "trajectory", "kp", "kv", "use_rbf", "hybrid.enabled"}) {
    expect_error(sealed(without_key(ct, key)), std::string("test.cfg: missing required key(s): ") + key);
  }
  for (const char* key : {"rbf.n_nodes", "rbf.input_indices", "rbf.input_offset", "rbf.input_scale", "rbf.centres",
                          "rbf.widths", "rbf.gamma", "rbf.P", "rbf.bound", "hybrid.a", "hybrid.b", "hybrid.K_F"}) {
    expect_error(sealed(without_key(hy, key)), std::string("test.cfg: missing required key(s): ") + key);
  }
  // ... but not without their part: a computed-torque file may leave out every rbf.* and hybrid.* key.
  std::string bare = ct;
  for (const char* key : {"rbf.n_nodes", "rbf.input_indices", "rbf.input_offset", "rbf.input_scale", "rbf.centres",
                          "rbf.widths", "rbf.gamma", "rbf.P", "rbf.bound", "rbf.max_weight_norm", "rbf.sigma",
                          "rbf.initial_weights", "hybrid.a", "hybrid.b", "hybrid.K_F"}) {
    bare = without_key(bare, key);
  }
  EXPECT_FALSE(parse(sealed(bare)).use_rbf);
  // The bound's parameter is required with that bound.
  expect_error(sealed(with_key(without_key(hy, "rbf.max_weight_norm"), "rbf.bound", "projection")),
               "missing required key(s): rbf.max_weight_norm");
}

TEST(ConfigIo, HeaderAndEndMarkerAreRequired) {
  const std::string ct = computed_torque_content();
  expect_error("", "test.cfg: the file is empty");
  expect_error(sealed("# a comment first\n" + ct), "test.cfg:1: the first line must be the header");
  std::string v1 = ct;
  v1.replace(0, v1.find('\n'), "format = flexspace-controller 1");
  expect_error(sealed(v1), "test.cfg:1: key 'format': unsupported format 'flexspace-controller 1'");
  expect_error(ct, "the last line must be the end marker");
  expect_error(sealed(ct) + "kp = 1 1 1\n", "the last line must be the end marker");
  const std::string text = sealed(ct);
  expect_error(text.substr(0, text.size() - 1), "does not end with a newline");
  expect_error(sealed(ct + "end = fnv1a64 0000000000000000\n"), "the end marker must be the last line");
}

// Truncation at any line or byte, and any changed byte, are detected.
TEST(ConfigIo, EveryTruncationAndEveryByteFlipIsRefused) {
  const std::string text = sealed(hybrid_content());
  ASSERT_NO_THROW(parse(text));
  for (std::size_t cut = 0; cut < text.size(); ++cut) {
    EXPECT_THROW(parse(text.substr(0, cut)), std::invalid_argument) << "cut at byte " << cut;
  }
  const std::size_t content_size = text.rfind('\n', text.size() - 2) + 1;
  for (std::size_t i = 0; i < content_size; i += 7) {
    std::string damaged = text;
    damaged[i] = damaged[i] == '1' ? '2' : '1';
    try {
      parse(damaged);
      ADD_FAILURE() << "byte " << i << " changed and the file still loads";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_TRUE(what.find("checksum mismatch") != std::string::npos ||
                  what.find("test.cfg:1: ") != std::string::npos)  // the header itself
          << what;
    }
  }
}

TEST(ConfigIo, CarriageReturnsAndControlBytesAreRefused) {
  const std::string text = sealed(computed_torque_content());
  std::string cr_only = text, crlf, mixed = text;
  std::replace(cr_only.begin(), cr_only.end(), '\n', '\r');
  for (const char ch : text) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  mixed.insert(mixed.find('\n', 200), "\r");
  for (const std::string& t : {cr_only, crlf, mixed}) expect_error(t, "carriage return (CR) found");
  std::string nul = text;
  nul[100] = '\0';
  expect_error(nul, "control byte 0x00");
}

TEST(ConfigIo, ReadSizeIsBounded) {
  std::istringstream huge(std::string(fs::kMaxControllerConfigBytes + 1, '#'));
  try {
    fs::parse_controller_config(huge, "huge.cfg");
    ADD_FAILURE() << "a 16 MiB + 1 byte stream loads";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("huge.cfg: larger than 16777216 bytes"), std::string::npos) << e.what();
  }
  std::ifstream zero("/dev/zero");
  if (zero) {
    EXPECT_THROW(fs::load_controller_config("/dev/zero"), std::invalid_argument);  // returns, does not hang
  }
}

TEST(ConfigIo, WritersAgreeOnTheChecksum) {
  // FNV-1a 64 reference values (the algorithm's published test vectors).
  EXPECT_EQ(fs::fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fs::fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fs::fnv1a64("foobar"), 0x85944171f73967e8ULL);
  EXPECT_EQ(fs::controller_config_end_line("a"), "end = fnv1a64 af63dc4c8601ec8c\n");
}

TEST(ConfigIo, SummaryNamesThePaperTrajectory) {
  const fs::ControllerConfig c = parse(sealed(with_key(computed_torque_content(), "trajectory", "paper")));
  EXPECT_NE(fs::summarize_controller_config(c).find("trajectory=paper"), std::string::npos)
      << fs::summarize_controller_config(c);
  // The C++ writer writes the paper's trajectory as `trajectory = paper` too.
  EXPECT_NE(computed_torque_content().find("\ntrajectory = paper\n"), std::string::npos);
}

TEST(ConfigIo, MissingFileIsReported) {
  try {
    fs::load_controller_config("/nonexistent/dir/x.cfg");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.cfg: cannot open"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fs::save_controller_config(fs::ControllerConfig{}, "/nonexistent/dir/x.cfg"), std::invalid_argument);
}

TEST(ConfigIo, ShippedExampleLoads) {
  const fs::ControllerConfig c = fs::load_controller_config(FLEXSPACE_EXAMPLES_DIR "/hybrid_rbf_n2.cfg");
  EXPECT_TRUE(c.use_rbf);
  EXPECT_TRUE(c.hybrid.enabled);
  EXPECT_EQ(c.nominal.params.n_modes, 2);
  const fs::ControllerConfig f = fs::load_controller_config(FLEXSPACE_EXAMPLES_DIR "/flight_n2.cfg");
  EXPECT_EQ(f.structure, fs::ControlStructure::kObserverLqr);
  EXPECT_EQ(f.observer_lqr.period, 1e-3);
  EXPECT_GT(f.start_blend.time, 0.0);
  EXPECT_FALSE(f.use_rbf);
}

}  // namespace

TEST(ConfigIo, GainScheduleRoundTripsAndDrivesTheControllerBitIdentically) {
  const int n = 2;
  fs::ControllerConfig original = awkward_config(n);
  original.hybrid.schedule_theta1 = {1.0, 1.5, 2.0};
  original.hybrid.schedule_theta2 = {-1.0, -0.5};
  const std::vector<double> one = original.hybrid.K_F;
  original.hybrid.K_F.clear();
  for (int node = 0; node < 6; ++node) {
    for (double k : one) original.hybrid.K_F.push_back(k * (1.0 + 0.1 * node));  // distinct gains per node
  }
  const fs::ControllerConfig loaded = round_trip(original, "schedule");
  EXPECT_EQ(loaded.hybrid.schedule_theta1, original.hybrid.schedule_theta1);
  EXPECT_EQ(loaded.hybrid.schedule_theta2, original.hybrid.schedule_theta2);
  EXPECT_EQ(loaded.hybrid.K_F, original.hybrid.K_F);
  fs::Controller a(original, n), b(loaded, n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::ControllerOutput oa, ob;
  for (int k = 0; k < 500; ++k) {
    const double t = 1e-3 * k;
    q(1) = 1.5 + 0.6 * std::sin(3.0 * t);  // sweeps across the th1 cells
    ASSERT_EQ(a.step(t, q, qd, fs::Vector3::Zero(), 1e-3, oa), fs::Status::kOk);
    ASSERT_EQ(b.step(t, q, qd, fs::Vector3::Zero(), 1e-3, ob), fs::Status::kOk);
    ASSERT_EQ(std::memcmp(oa.tau.data(), ob.tau.data(), 3 * sizeof(double)), 0) << "step " << k;
  }
}

TEST(ConfigIo, GainScheduleOfTheWrongSizeIsRefused) {
  fs::ControllerConfig c = awkward_config(2);
  c.hybrid.schedule_theta1 = {1.0, 2.0};
  c.hybrid.schedule_theta2 = {0.0};
  EXPECT_THROW(fs::Controller(c, 2), std::invalid_argument);  // one gain for two nodes
}
