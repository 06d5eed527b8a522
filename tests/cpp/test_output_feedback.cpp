// The output-feedback flight step's contract: its update rule against the formula written out
// with plain dynamic matrices, the clip it tells its filter about, the frozen integral at a limit,
// the run-time reference, the sizes and period it refuses, the state it keeps on failure.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include <Eigen/LU>

#include "flexspace/control/config_io.hpp"
#include "flexspace/control/controller.hpp"
#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/dynamics/mode_shapes.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

Eigen::MatrixXd row_major(const std::vector<double>& v, int rows, int cols) {
  Eigen::MatrixXd M(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) M(i, j) = v[i * cols + j];
  return M;
}

fs::Measurement sample(double t, int gauges, double scale) {
  fs::Measurement m;
  m.t = t;
  m.angle = fs::Vector3(0.1, 1.2, -0.9) + scale * fs::Vector3(1e-3, -2e-3, 3e-3) * (1 + t);
  m.rate = fs::Vector3(0.0, 0.3, -0.2) + scale * fs::Vector3(-1e-2, 2e-2, 1e-2);
  m.curvature = fs::GaugeVector::Zero(gauges);
  for (int j = 0; j < gauges; ++j) m.curvature(j) = scale * 1e-3 * (j + 1) * std::cos(7 * t);
  return m;
}

// The law of output_feedback.hpp, written out once more with dynamic matrices, for two samples.
TEST(OutputFeedback, StepFollowsTheWrittenOutUpdateRule) {
  for (const int n : {1, 2, 4, 6}) {
    const int G = 3;
    fs::ControllerConfig c = fs::testing::output_feedback_config(n, G);
    c.output_feedback.torque_limit = fs::Vector3::Constant(1e6);  // no clip in this test
    c.output_feedback.torque_rate_limit = fs::Vector3::Constant(1e12);
    fs::Controller ctl(c, n);
    const fs::OutputFeedbackConfig& o = c.output_feedback;
    const int nd = 3 + n, ns = 2 * nd, nx = ns + 3;
    const Eigen::MatrixXd Ad = row_major(o.Ad, ns, ns), Bd = row_major(o.Bd, ns, 3), Bf = row_major(o.Bf, ns, n),
                          L = row_major(o.L, nx, 6 + G), K = row_major(o.K, 3, ns + 6);
    Eigen::MatrixXd Cy = Eigen::MatrixXd::Zero(6 + G, nx);
    Cy.block(0, 0, 3, 3).setIdentity();
    Cy.block(3, nd, 3, 3).setIdentity();
    for (int j = 0; j < G; ++j)
      for (int i = 0; i < n; ++i) Cy(6 + j, 3 + i) = fs::shape_function(c.nominal.params.shapes, i + 1, 1.0, o.gauges[j], 2);
    fs::Model model(c.nominal.params);
    fs::Data data(model);
    Eigen::VectorXd x_pred = Eigen::VectorXd::Zero(nx), g = Eigen::VectorXd::Zero(n);
    Eigen::Vector3d xi = Eigen::Vector3d::Zero(), p = Eigen::Vector3d::Zero();
    const double T = o.period;
    for (int k = 0; k < 3; ++k) {
      const double t = 0.2 + k * T;
      const fs::Measurement m = sample(t, G, 1.0);
      fs::ControllerOutput out;
      ASSERT_EQ(ctl.step(m, T, out), fs::Status::kOk);
      fs::TrajectorySample r, a;
      c.trajectory.evaluate(t, r);
      c.trajectory.evaluate(t + 1.5 * T, a);
      Eigen::VectorXd q = Eigen::VectorXd::Zero(nd), qd = q, qdd = q;
      q.head(3) = a.position;
      qd.head(3) = a.velocity;
      qdd.head(3) = a.acceleration;
      const Eigen::VectorXd h = fs::inverse_dynamics(model, data, q, qd, qdd);
      Eigen::VectorXd y(6 + G);
      y << m.angle - r.position, m.rate - r.velocity, m.curvature;
      const Eigen::VectorXd x = x_pred + L * (y - Cy * x_pred);
      // the modal error from the quasi-static bending K^-1 g of the interval in flight
      const Eigen::MatrixXd Kinv = model.stiffness().inverse();
      const Eigen::VectorXd g_next = -h.tail(n);
      Eigen::VectorXd z = x.head(ns);
      z.segment(3, n) -= Kinv * g;
      if (k > 0) z.segment(nd + 3, n) -= Kinv * (g_next - g) / T;
      Eigen::VectorXd s(ns + 6);
      s << xi, z, p;
      const Eigen::Vector3d u = -K * s - x.tail(3);
      const Eigen::Vector3d tau = h.head(3) + u;
      EXPECT_NEAR((out.tau - tau).norm(), 0.0, 1e-9 * (1 + tau.norm())) << "n = " << n << ", k = " << k;
      Eigen::VectorXd next(nx);
      next.head(ns) = Ad * x.head(ns) + Bd * (p + x.tail(3)) + Bf * g;
      next.tail(3) = x.tail(3);
      x_pred = next;
      xi += T * (m.angle - r.position);
      p = tau - h.head(3);
      g = -h.tail(n);
      EXPECT_NEAR((ctl.state().x_pred - x_pred).norm(), 0.0, 1e-9 * (1 + x_pred.norm()));
      EXPECT_NEAR((ctl.state().xi - xi).norm(), 0.0, 1e-15);
    }
  }
}

TEST(OutputFeedback, ClipsToItsLimitsTellsItsFilterAndFreezesTheIntegral) {
  const int n = 2, G = 3;
  fs::ControllerConfig c = fs::testing::output_feedback_config(n, G);
  c.output_feedback.torque_limit = fs::Vector3(1e-3, 1e6, 1e6);  // joint 0 always at its limit
  fs::Controller ctl(c, n);
  fs::ControllerOutput out;
  const double T = c.output_feedback.period;
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(ctl.step(sample(k * T, G, 1.0), T, out), fs::Status::kOk);
    EXPECT_LE(std::abs(out.tau(0)), 1e-3);
  }
  EXPECT_EQ(ctl.state().xi(0), 0.0);  // never integrated into the limit
  EXPECT_NE(ctl.state().xi(1), 0.0);
  // The torque in flight the filter will be told about is the clipped one, less the feed-forward.
  fs::Controller probe(c, n);
  ASSERT_EQ(probe.step(sample(0.0, G, 1.0), T, out), fs::Status::kOk);
  fs::Model model(c.nominal.params);
  fs::Data data(model);
  fs::TrajectorySample a;
  c.trajectory.evaluate(1.5 * T, a);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(3 + n), qd = q, qdd = q;
  q.head(3) = a.position;
  qd.head(3) = a.velocity;
  qdd.head(3) = a.acceleration;
  const Eigen::Vector3d ff = fs::inverse_dynamics(model, data, q, qd, qdd).head(3);
  EXPECT_NEAR((probe.state().p_flight - (out.tau - ff)).norm(), 0.0, 1e-12);
}

TEST(OutputFeedback, RateLimitHoldsBetweenSamples) {
  const int n = 2, G = 3;
  fs::ControllerConfig c = fs::testing::output_feedback_config(n, G);
  c.output_feedback.torque_rate_limit = fs::Vector3::Constant(100.0);  // 0.1 N m per 1 ms sample
  fs::Controller ctl(c, n);
  fs::ControllerOutput out;
  const double T = c.output_feedback.period;
  fs::Vector3 prev = fs::Vector3::Zero();
  for (int k = 0; k < 6; ++k) {
    ASSERT_EQ(ctl.step(sample(k * T, G, 30.0), T, out), fs::Status::kOk);
    if (k > 0) {
      EXPECT_LE((out.tau - prev).cwiseAbs().maxCoeff(), 0.1 + 1e-12);
    }
    prev = out.tau;
  }
}

TEST(OutputFeedback, RunTimeReferenceReplacesTheTrajectory) {
  const int n = 2, G = 3;
  const fs::ControllerConfig c = fs::testing::output_feedback_config(n, G);
  const double T = c.output_feedback.period, t = 0.7;
  // The caller's sample equal to the file's trajectory at t: the same error, and a feed-forward
  // that differs only by the extrapolation to t + 3T/2 (second order in the lead).
  fs::TrajectorySample r;
  c.trajectory.evaluate(t, r);
  fs::Controller a(c, n), b(c, n);
  fs::ControllerOutput oa, ob;
  ASSERT_EQ(a.step(sample(t, G, 1.0), T, oa), fs::Status::kOk);
  ASSERT_EQ(b.step(sample(t, G, 1.0), r, T, ob), fs::Status::kOk);
  EXPECT_EQ(oa.er, ob.er);
  // The only difference is the reference extrapolated over 3T/2: an acceleration off by about
  // jerk * 3T/2 = (pi/3)^3 * 1.5e-3 = 1.7e-3 rad/s^2, against |r''| of about 1 rad/s^2.
  EXPECT_LT((oa.tau - ob.tau).norm(), 2e-3 * (1 + oa.tau.norm()));
  EXPECT_GT((oa.tau - ob.tau).norm(), 0.0);  // the two paths do differ: the caller's sample is used
  // A different reference moves the error by exactly the difference.
  fs::TrajectorySample shifted = r;
  shifted.position += fs::Vector3(0.01, -0.02, 0.03);
  fs::Controller d(c, n);
  fs::ControllerOutput od;
  ASSERT_EQ(d.step(sample(t, G, 1.0), shifted, T, od), fs::Status::kOk);
  EXPECT_NEAR((ob.er - od.er - fs::Vector3(0.01, -0.02, 0.03)).norm(), 0.0, 1e-15);
}

TEST(OutputFeedback, RefusesWrongGaugesPeriodAndNonFiniteAndKeepsItsState) {
  const int n = 2, G = 3;
  const fs::ControllerConfig c = fs::testing::output_feedback_config(n, G);
  fs::Controller ctl(c, n);
  fs::ControllerOutput out;
  const double T = c.output_feedback.period;
  ASSERT_EQ(ctl.step(sample(0.0, G, 1.0), T, out), fs::Status::kOk);
  const fs::ControllerState before = ctl.state();
  EXPECT_EQ(ctl.step(sample(T, G - 1, 1.0), T, out), fs::Status::kBadSize);
  EXPECT_EQ(ctl.step(sample(T, G, 1.0), 2 * T, out), fs::Status::kBadPeriod);
  fs::Measurement bad = sample(T, G, 1.0);
  bad.curvature(1) = std::nan("");
  EXPECT_EQ(ctl.step(bad, T, out), fs::Status::kNonFiniteInput);
  EXPECT_EQ(out.tau, fs::Vector3::Zero());
  EXPECT_EQ(ctl.state().x_pred, before.x_pred);
  EXPECT_EQ(ctl.state().xi, before.xi);
  EXPECT_EQ(ctl.state().samples, before.samples);
}

TEST(OutputFeedback, ConstructionNamesAWrongMatrixSize) {
  fs::ControllerConfig c = fs::testing::output_feedback_config(2, 3);
  c.output_feedback.L.pop_back();
  try {
    fs::Controller ctl(c, 2);
    FAIL() << "a wrong L size was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("OutputFeedbackConfig.L has"), std::string::npos) << e.what();
  }
}

TEST(OutputFeedback, FileRoundTripsExactlyWithItsCheckRecord) {
  // A real design (the reader refuses matrices that are not one: see the test below).
  fs::ControllerConfig c = fs::load_controller_config(std::string(FLEXSPACE_EXAMPLES_DIR) + "/flight_realistic_n2.cfg");
  c.output_feedback.check.plant_n_modes = 6;
  c.output_feedback.check.cases = 17;
  c.output_feedback.check.worst_radius = 0.9971;
  c.output_feedback.check.worst_late_error = 4.2e-5;
  c.output_feedback.check.delay = 1e-3;
  c.output_feedback.check.relative_uncertainty = 0.1;
  c.output_feedback.check.tip_mass_max = 0.5;
  std::ostringstream os;
  fs::write_controller_config(c, os);
  const fs::ControllerConfig r = fs::parse_controller_config_text(os.str(), "<test>");
  ASSERT_EQ(r.structure, fs::ControlStructure::kOutputFeedback);
  const fs::OutputFeedbackConfig &a = c.output_feedback, &b = r.output_feedback;
  EXPECT_EQ(a.Ad, b.Ad);
  EXPECT_EQ(a.Bd, b.Bd);
  EXPECT_EQ(a.Bf, b.Bf);
  EXPECT_EQ(a.L, b.L);
  EXPECT_EQ(a.K, b.K);
  EXPECT_EQ(a.gauges, b.gauges);
  EXPECT_EQ(a.torque_limit, b.torque_limit);
  EXPECT_EQ(a.torque_rate_limit, b.torque_rate_limit);
  EXPECT_EQ(b.region_theta1[1], a.region_theta1[1]);
  EXPECT_EQ(b.region_theta2[0], a.region_theta2[0]);
  EXPECT_EQ(b.design_point[0], a.design_point[0]);
  EXPECT_EQ(b.design_point[1], a.design_point[1]);
  EXPECT_EQ(b.check.plant_n_modes, 6);
  EXPECT_EQ(b.check.cases, 17);
  EXPECT_EQ(b.check.worst_radius, 0.9971);
  EXPECT_EQ(b.check.worst_late_error, 4.2e-5);
  EXPECT_EQ(b.check.tip_mass_max, 0.5);
}

// The file's design compared with the file's own plant: an edited mass or a model linearized
// elsewhere is refused, and so are gains and a filter that do not hold even that model.
TEST(OutputFeedback, ReaderRefusesADesignThatIsNotForTheFilesPlant) {
  const fs::ControllerConfig good =
      fs::load_controller_config(std::string(FLEXSPACE_EXAMPLES_DIR) + "/flight_realistic_n2.cfg");
  const auto refusal = [](const fs::ControllerConfig& c) {
    std::ostringstream os;
    fs::write_controller_config(c, os);
    fs::ControllerConfig out;
    char message[1024];
    const fs::Status st = fs::read_controller_config_text(os.str(), "<edited>", out, message, sizeof message);
    return st == fs::Status::kOk ? std::string() : std::string(message);
  };
  EXPECT_EQ(refusal(good), "");
  fs::ControllerConfig c = good;
  c.nominal.params.m1 = 2300.0;
  EXPECT_NE(refusal(c).find("not the one-period map of the file's nominal plant (m1 = 2300 kg"), std::string::npos)
      << refusal(c);
  c = good;
  c.nominal.params.EI *= 1.01;
  EXPECT_NE(refusal(c).find("not the one-period map"), std::string::npos) << refusal(c);
  c = good;
  c.output_feedback.design_point[1] += 0.2;  // linearized elsewhere than recorded
  EXPECT_NE(refusal(c).find("not the one-period map"), std::string::npos) << refusal(c);
  c = good;
  c.output_feedback.design_point[0] = c.output_feedback.design_point[1] = std::nan("");  // not recorded: not compared
  c.nominal.params.m1 = 2.2;
  EXPECT_EQ(refusal(c), "");
  c = good;
  for (double& k : c.output_feedback.K) k = -k;
  EXPECT_NE(refusal(c).find("output_feedback.K: the LQR loop"), std::string::npos) << refusal(c);
  c = good;
  for (double& l : c.output_feedback.L) l = -l;
  EXPECT_NE(refusal(c).find("output_feedback.L: the filter's error map"), std::string::npos) << refusal(c);
}

}  // namespace
