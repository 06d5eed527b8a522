// Controller configuration file: exact round trips for every trajectory kind, errors that name
// the line and the key, and a loaded configuration that drives a Controller bit-identically.
#include <gtest/gtest.h>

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

TEST(ConfigIo, MinimalHandWrittenFile) {
  std::istringstream in(
      "# computed torque on the paper's nominal model\n"
      "kp = 2 2 2   # [1/s^2]\n"
      "kv = +3 3 3e0\n"
      "\n"
      "trajectory = constant\n"
      "trajectory.position = 0 \\\n"
      "   1.5 -0.5\n");
  const fs::ControllerConfig c = fs::parse_controller_config(in, "inline");
  EXPECT_EQ(c.kp, fs::Vector3::Constant(2.0));
  EXPECT_EQ(c.kv, fs::Vector3::Constant(3.0));
  EXPECT_EQ(c.trajectory.kind(), fs::TrajectoryKind::kConstant);
  EXPECT_EQ(c.trajectory.constant_position(), fs::Vector3(0.0, 1.5, -0.5));
  EXPECT_FALSE(c.use_rbf);
  EXPECT_EQ(c.nominal.params.n_modes, 2);
  EXPECT_EQ(c.nominal.mass_scale, 0.9);
  EXPECT_FALSE(fs::summarize_controller_config(c).empty());
}

// The message must carry the source, the line and the key.
void expect_error(const std::string& text, const std::string& must_contain) {
  std::istringstream in(text);
  try {
    fs::parse_controller_config(in, "test.cfg");
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(must_contain), std::string::npos)
        << "message '" << e.what() << "' lacks '" << must_contain << "'";
  }
}

TEST(ConfigIo, BadInputNamesLineAndKey) {
  expect_error("kp = 1 1 1\nkv = 1 x 1\n", "test.cfg:2: key 'kv': value #2 'x' is not a number");
  expect_error("kp = 1 1\n", "test.cfg:1: key 'kp': expected 3 values, got 2");
  expect_error("\n\nkpp = 1 1 1\n", "test.cfg:3: key 'kpp': unknown key");
  expect_error("kp = 1 1 1\nkp = 2 2 2\n", "test.cfg:2: key 'kp': repeated (first set on line 1)");
  expect_error("use_rbf = maybe\n", "test.cfg:1: key 'use_rbf': 'maybe' is not a boolean");
  expect_error("just words\n", "test.cfg:1: expected 'key = value'");
  expect_error("rbf.bound = soft\n", "key 'rbf.bound': 'soft' is not one of: none, projection, sigma");
  expect_error("trajectory = spline\n", "key 'trajectory'");
  expect_error("trajectory = constant\ntrajectory.amplitude = 1 1 1\n",
               "test.cfg:2: key 'trajectory.amplitude': not used by trajectory = constant");
  expect_error("trajectory = quintic\ntrajectory.start = 0 0 0\ntrajectory.goal = 1 1 1\ntrajectory.duration = -1\n",
               "test.cfg:1: key 'trajectory': QuinticSpec.duration");
  expect_error("trajectory = sinusoid\ntrajectory.amplitude = 1 1 1\n", "needs trajectory.angular_frequency");
  expect_error("nominal.n_modes = 9\n", "test.cfg:1: key 'nominal.n_modes': n_modes = 9 must be in 1..6");
  expect_error("nominal.n_modes = 2\nnominal.damping_ratio = 0 0 0\n",
               "test.cfg:2: key 'nominal.damping_ratio': expected 2 values, got 3");
  expect_error("rbf.n_nodes = 2\nrbf.input_indices = 0 1\nrbf.centres = 1 2 3\n",
               "test.cfg:3: key 'rbf.centres': expected 4 values, got 3");
  expect_error("rbf.input_indices = 0 13\n", "key 'rbf.input_indices': index 13 is outside");
  expect_error("hybrid.K_F = 1 2 3\n", "key 'hybrid.K_F': expected 30 values, got 3");
  expect_error("format = flexspace-controller 2\n", "key 'format': unsupported format");
  expect_error("kp = 1 1\\\n", "the file ends after a continuation backslash");
  // Semantic problems found when the controller is built: the file, and the field.
  expect_error("kp = 1 -1 1\n", "test.cfg: invalid configuration: ControllerConfig.kp[1]");
  expect_error("nominal.m0 = 0\n", "test.cfg: invalid nominal parameters: PlantParams.m0");
  expect_error("hybrid.enabled = true\n", "HybridConfig.K_F has 0 entries");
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
