// The safety layer of Controller::step (time, plausibility, torque clip, monitor, start blend from
// the first sample), the validation of every field of every structure (constructor and reader
// alike), the reader's sense checks and the writer's private temporary file.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "flexspace/control/config_io.hpp"
#include "flexspace/control/controller.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

constexpr double kT = 1e-3;

// q on the desired trajectory at t (eta = 0), plus `offset` on every joint angle.
void on_trajectory(fs::Controller& c, double t, fs::VectorX& q, fs::VectorX& qd, double offset = 0.0) {
  const fs::TrajectorySample& d = c.desired_at(t);
  q.setZero(fs::kNumRigid + c.n_modes());
  qd.setZero(fs::kNumRigid + c.n_modes());
  q.head<3>() = d.position + fs::Vector3::Constant(offset);
  qd.head<3>() = d.velocity;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no exception)";
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// The text without its end marker, `edit` applied line by line (false drops the line), resealed.
std::string resealed(const std::string& text, const std::function<bool(std::string&)>& edit) {
  std::istringstream in(text);
  std::string line, content;
  while (std::getline(in, line)) {
    if (line.rfind("end = fnv1a64 ", 0) == 0) break;
    if (edit(line)) content += line + "\n";
  }
  return content + fs::controller_config_end_line(content);
}

const std::string kFlightFile = std::string(FLEXSPACE_EXAMPLES_DIR) + "/flight_n2.cfg";
const std::string kHybridFile = std::string(FLEXSPACE_EXAMPLES_DIR) + "/hybrid_rbf_n2.cfg";

bool is_gain_line(const std::string& line) {
  return line.rfind("observer_lqr.K =", 0) == 0 || line.rfind("                 ", 0) == 0;
}

// ---------------------------------------------------------------------------------------------
// Time

TEST(StepSafety, TimeThatGoesBackwardsOrLeavesTheSampleGridIsRefusedAndChangesNothing) {
  for (const fs::ControlStructure structure : {fs::ControlStructure::kObserverLqr, fs::ControlStructure::kPaper}) {
    fs::ControllerConfig cfg = fs::testing::observer_lqr_config(2, kT, false);
    cfg.structure = structure;
    fs::Controller c(cfg, 2);
    fs::VectorX q, qd;
    fs::ControllerOutput out;
    const double t0 = 0.7;  // any start time
    for (int k = 0; k < 5; ++k) {
      on_trajectory(c, t0 + k * kT, q, qd);
      ASSERT_EQ(c.step(t0 + k * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk) << k;
    }
    const fs::ControllerState before = c.state();
    const double due = t0 + 5 * kT;
    for (const double t : {due - kT, due - 0.3 * kT, due + 0.3 * kT, due + kT, due + 100 * kT}) {
      EXPECT_EQ(c.step(t, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kBadTime) << t - due;
      EXPECT_TRUE(out.tau.isZero());
      EXPECT_EQ(c.state().samples, before.samples);
      EXPECT_EQ(c.state().xi, before.xi);
      EXPECT_EQ(c.state().t_next, before.t_next);
    }
    // Jitter within the tolerance (0.25 T by default) is a sample on time.
    EXPECT_EQ(c.step(due + 0.2 * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk);
    EXPECT_EQ(c.step(due + kT - 0.2 * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk);
  }
}

TEST(StepSafety, DriftIsMeasuredAgainstTheSampleCountNotTheLastSample) {
  fs::Controller c(fs::testing::observer_lqr_config(2, kT, false), 2);
  fs::VectorX q, qd;
  fs::ControllerOutput out;
  on_trajectory(c, 0.0, q, qd);
  // Each sample 0.1 T late against its predecessor: fine for two samples, refused at the third.
  fs::Status st = fs::Status::kOk;
  int k = 0;
  for (; k < 10 && st == fs::Status::kOk; ++k) st = c.step(k * 1.1 * kT, q, qd, fs::Vector3::Zero(), kT, out);
  EXPECT_EQ(st, fs::Status::kBadTime);
  EXPECT_EQ(k, 4);  // t = 3.3 T: 0.3 T off its slot
}

// ---------------------------------------------------------------------------------------------
// Plausibility

TEST(StepSafety, ImplausibleMeasurementsNeverReachTheLaw) {
  fs::ControllerConfig cfg = fs::testing::observer_lqr_config(2, kT, false);
  cfg.safety.angle_bound = fs::Vector3(3.2, 3.2, 3.2);
  cfg.safety.rate_bound = fs::Vector3::Constant(10.0);
  cfg.safety.modal_bound = 0.5;
  cfg.safety.modal_rate_bound = 5.0;
  fs::Controller c(cfg, 2);
  fs::VectorX q, qd;
  fs::ControllerOutput out;
  on_trajectory(c, 0.0, q, qd);
  ASSERT_EQ(c.step(0.0, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk);
  const struct {
    int index;
    bool rate;
    double value;
  } lies[] = {{1, false, 3.3}, {2, false, -4.0}, {0, true, 11.0}, {3, false, 0.6}, {4, true, -6.0}};
  for (const auto& lie : lies) {
    fs::VectorX ql = q, qdl = qd;
    (lie.rate ? qdl : ql)(lie.index) = lie.value;
    EXPECT_EQ(c.step(kT, ql, qdl, fs::Vector3::Zero(), kT, out), fs::Status::kImplausibleMeasurement)
        << lie.index << " " << lie.value;
    EXPECT_TRUE(out.tau.isZero());
    EXPECT_EQ(c.state().samples, 1);
  }
  EXPECT_EQ(c.step(kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk);
}

// ---------------------------------------------------------------------------------------------
// Torque clip

TEST(StepSafety, TheTorqueIsClippedTheClipReportedAndTheObserverToldTheClippedTorque) {
  fs::ControllerConfig cfg = fs::testing::observer_lqr_config(2, kT, false);
  cfg.start_blend.time = 0.0;  // the full initial error: a large demand
  fs::Controller free_run(cfg, 2);
  fs::VectorX q = fs::testing::initial_q(2), qd = fs::VectorX::Zero(5);
  fs::ControllerOutput a, b;
  ASSERT_EQ(free_run.step(0.0, q, qd, fs::Vector3::Zero(), kT, a), fs::Status::kOk);
  const fs::Vector3 limit = 0.5 * a.tau.cwiseAbs();  // every axis above its limit
  ASSERT_GT(limit.minCoeff(), 0.0);
  cfg.safety.torque_limit = limit;
  fs::Controller clipped(cfg, 2);
  ASSERT_EQ(clipped.step(0.0, q, qd, fs::Vector3::Zero(), kT, b), fs::Status::kOk);
  EXPECT_EQ(b.tau_demand, a.tau);                           // the same law, the demand reported
  EXPECT_EQ(b.clipped, 0b111);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(b.tau(i), std::copysign(limit(i), a.tau(i)));
  EXPECT_EQ(a.clipped, 0);
  EXPECT_EQ(a.tau_demand, a.tau);
  // What the observer predicts from is the torque commanded, not the demand.
  EXPECT_EQ(clipped.state().tau_prev, b.tau);
  EXPECT_EQ(free_run.state().tau_prev, a.tau);
}

// ---------------------------------------------------------------------------------------------
// Monitor

TEST(StepSafety, TheMonitorReportsTrackingLostAfterSettlingAndDivergedAtOnceAndLatches) {
  fs::ControllerConfig cfg = fs::testing::observer_lqr_config(2, kT, false);
  cfg.safety.tracking_error = 0.01;
  cfg.safety.t_settle = 0.0045;
  cfg.safety.diverged_error = 0.5;
  fs::Controller c(cfg, 2);
  fs::VectorX q, qd;
  fs::ControllerOutput out;
  const double t0 = 2.0;
  // 0.05 rad off: within the settling time the monitor says nothing...
  for (int k = 0; k <= 4; ++k) {
    on_trajectory(c, t0 + k * kT, q, qd, 0.05);
    ASSERT_EQ(c.step(t0 + k * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk) << k;
  }
  // ... from t0 + t_settle on, tracking is lost: the step ran (torque, state advanced).
  on_trajectory(c, t0 + 5 * kT, q, qd, 0.05);
  EXPECT_EQ(c.step(t0 + 5 * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kTrackingLost);
  EXPECT_TRUE(fs::is_monitor_status(fs::Status::kTrackingLost));
  EXPECT_FALSE(out.tau.isZero());
  EXPECT_EQ(c.state().samples, 6);
  // Back on the trajectory: still lost (latched) until reset.
  on_trajectory(c, t0 + 6 * kT, q, qd);
  EXPECT_EQ(c.step(t0 + 6 * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kTrackingLost);
  // Far off: diverged, which outranks tracking lost.
  on_trajectory(c, t0 + 7 * kT, q, qd, 0.6);
  EXPECT_EQ(c.step(t0 + 7 * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kDiverged);
  c.reset();
  on_trajectory(c, 0.0, q, qd);
  EXPECT_EQ(c.step(0.0, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk);
}

TEST(StepSafety, TheMonitorSaysDivergedForATorqueDemandNoActuatorGives) {
  fs::ControllerConfig cfg = fs::testing::observer_lqr_config(2, kT, false);
  cfg.start_blend.time = 0.0;
  cfg.safety.torque_limit = fs::Vector3::Constant(30.0);
  cfg.safety.diverged_torque = 1e3;
  fs::Controller c(cfg, 2);
  fs::VectorX q = fs::testing::initial_q(2), qd = fs::VectorX::Zero(5);
  fs::ControllerOutput out;
  qd(1) = 50.0;  // a rate error the gains answer with far more than 1e3 N m
  EXPECT_EQ(c.step(0.0, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kDiverged);
  EXPECT_GT(out.tau_demand.cwiseAbs().maxCoeff(), 1e3);
  EXPECT_LE(out.tau.cwiseAbs().maxCoeff(), 30.0);
}

// ---------------------------------------------------------------------------------------------
// Start blend

TEST(StepSafety, TheStartBlendIsMeasuredFromTheFirstSampleWhateverItsTime) {
  for (const fs::ControlStructure structure : {fs::ControlStructure::kObserverLqr, fs::ControlStructure::kPaper}) {
    fs::ControllerConfig cfg = fs::testing::observer_lqr_config(2, kT, false);
    cfg.structure = structure;
    cfg.start_blend.time = 2.0;
    std::vector<double> first_torque;
    for (const double t0 : {0.0, 1.0, 3.0}) {
      fs::Controller c(cfg, 2);
      fs::VectorX q, qd;
      fs::ControllerOutput out;
      on_trajectory(c, t0, q, qd, 0.3);  // 0.3 rad off the trajectory at the start
      ASSERT_EQ(c.step(t0, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk);
      // The reference starts at the measured state: no error for the law to answer.
      EXPECT_NEAR((out.reference.position - q.head<3>()).norm(), 0.0, 1e-12) << t0;
      EXPECT_NEAR((out.reference.velocity - qd.head<3>()).norm(), 0.0, 1e-12) << t0;
      // and reaches the trajectory start_blend.time after the first sample.
      for (int k = 1; k <= 2100; ++k) {
        ASSERT_EQ(c.step(t0 + k * kT, q, qd, fs::Vector3::Zero(), kT, out), fs::Status::kOk);
        if (k == 1900) {
          EXPECT_GT((out.reference.position - out.desired.position).norm(), 0.0);
        }
      }
      EXPECT_EQ((out.reference.position - out.desired.position).norm(), 0.0) << t0;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Validation: every field of every structure, constructor and create() alike

TEST(ControllerValidation, EveryObserverLqrFieldIsCheckedWithItsName) {
  const fs::ControllerConfig good = fs::testing::observer_lqr_config(2, kT, false);
  const struct {
    const char* field;
    std::function<void(fs::ControllerConfig&)> spoil;
  } cases[] = {
      {"period", [](fs::ControllerConfig& c) { c.observer_lqr.period = std::nan(""); }},
      {"period", [](fs::ControllerConfig& c) { c.observer_lqr.period = 0.0; }},
      {"observer_gain", [](fs::ControllerConfig& c) { c.observer_lqr.observer_gain = -5.0; }},
      {"observer_gain", [](fs::ControllerConfig& c) { c.observer_lqr.observer_gain = 1.5; }},
      {"prediction",
       [](fs::ControllerConfig& c) { c.observer_lqr.prediction = static_cast<fs::ObserverLqrConfig::Prediction>(7); }},
      {"schedule_theta2", [](fs::ControllerConfig& c) { c.observer_lqr.schedule_theta2.clear(); }},  // lone axis
      {"schedule_theta1", [](fs::ControllerConfig& c) { c.observer_lqr.schedule_theta1 = {2.0, 1.0}; }},
      {"schedule_theta2", [](fs::ControllerConfig& c) { c.observer_lqr.schedule_theta2 = {0.0, 0.0}; }},
      {"ObserverLqrConfig.K", [](fs::ControllerConfig& c) { c.observer_lqr.K.resize(15); }},  // 3 x 5
      {"ObserverLqrConfig.K", [](fs::ControllerConfig& c) { c.observer_lqr.K[7] = std::nan(""); }},
      {"use_rbf", [](fs::ControllerConfig& c) {
         c.use_rbf = true;
         c.rbf = fs::testing::line_rbf(2);
       }},
      {"StartBlendConfig.time", [](fs::ControllerConfig& c) { c.start_blend.time = -1.0; }},
      {"structure", [](fs::ControllerConfig& c) { c.structure = static_cast<fs::ControlStructure>(9); }},
      {"time_tolerance", [](fs::ControllerConfig& c) { c.safety.time_tolerance = 0.0; }},
      {"torque_limit[1]", [](fs::ControllerConfig& c) { c.safety.torque_limit(1) = -3.0; }},
      {"angle_bound[0]", [](fs::ControllerConfig& c) { c.safety.angle_bound(0) = std::nan(""); }},
      {"t_settle", [](fs::ControllerConfig& c) { c.safety.t_settle = std::numeric_limits<double>::infinity(); }},
      {"tracking_error", [](fs::ControllerConfig& c) { c.safety.tracking_error = 0.0; }},
  };
  for (const auto& k : cases) {
    fs::ControllerConfig bad = good;
    k.spoil(bad);
    const std::string thrown = message_of([&] { fs::Controller c(bad, 2); });
    EXPECT_NE(thrown.find(k.field), std::string::npos) << thrown;
    std::optional<fs::Controller> made;
    char message[512] = "";
    EXPECT_EQ(fs::Controller::create(bad, 2, made, message, sizeof message), fs::Status::kBadConfig) << k.field;
    EXPECT_FALSE(made.has_value());
    EXPECT_EQ(thrown, message);  // one validation, two ways to report it
  }
  std::optional<fs::Controller> made;
  char message[512] = "x";
  EXPECT_EQ(fs::Controller::create(good, 2, made, message, sizeof message), fs::Status::kOk);
  EXPECT_TRUE(made.has_value());
}

// ---------------------------------------------------------------------------------------------
// The reader: reproducers, sense checks, error-code entry

TEST(ConfigReaderSense, ALoneScheduleAxisWithAShortGainIsRefusedNotASegfault) {
  const std::string text = resealed(slurp(kFlightFile), [](std::string& line) {
    if (line.rfind("observer_lqr.schedule_theta2", 0) == 0) return false;
    if (line.rfind("observer_lqr.K =", 0) == 0) {
      std::istringstream in(line.substr(16));
      std::string kept = "observer_lqr.K =", token;
      for (int i = 0; i < 39 && in >> token; ++i) kept += " " + token;
      line = kept;
      return true;
    }
    return !is_gain_line(line);
  });
  const std::string m = message_of([&] { fs::parse_controller_config_text(text, "lone.cfg"); });
  EXPECT_NE(m.find("observer_lqr.schedule_theta2"), std::string::npos) << m;
  fs::ControllerConfig out;
  char message[512];
  EXPECT_EQ(fs::read_controller_config_text(text, "lone.cfg", out, message, sizeof message), fs::Status::kBadConfig);
  EXPECT_EQ(m, message);
}

TEST(ConfigReaderSense, NegatedGainsAreRefusedForTheRigidLoopTheyDestabilise) {
  const std::string text = resealed(slurp(kFlightFile), [](std::string& line) {
    if (!is_gain_line(line)) return true;
    const bool first = line.rfind("observer_lqr.K =", 0) == 0;
    std::istringstream in(first ? line.substr(16) : line);
    std::string out = first ? "observer_lqr.K =" : "                ", token;
    while (in >> token) out += " " + (token == "\\" ? token : token[0] == '-' ? token.substr(1) : "-" + token);
    line = out;
    return true;
  });
  const std::string m = message_of([&] { fs::parse_controller_config_text(text, "negated.cfg"); });
  EXPECT_NE(m.find("observer_lqr.K at schedule node"), std::string::npos) << m;
  EXPECT_NE(m.find("spectral radius"), std::string::npos) << m;
  // The shipped design passes the same check.
  EXPECT_NO_THROW(fs::load_controller_config(kFlightFile));
}

TEST(ConfigReaderSense, AnAbsurdPlantMassIsRefusedAgainstTheTorqueLimits) {
  // The shipped design with its actuator limits stated loads; the same with m1 = 2300 kg does not.
  const auto with = [&](const std::string& m1) {
    return resealed(slurp(kFlightFile), [&](std::string& line) {
      if (line.rfind("nominal.m1 =", 0) == 0) line = "nominal.m1 = " + m1;
      if (line.rfind("start_blend =", 0) == 0) line += "\nsafety.torque_limit = 60 60 60";
      return true;
    });
  };
  const fs::ControllerConfig c = fs::parse_controller_config_text(with("2.0"), "limits.cfg");
  EXPECT_EQ(c.safety.torque_limit, fs::Vector3::Constant(60.0));
  const std::string m = message_of([&] { fs::parse_controller_config_text(with("2300"), "heavy.cfg"); });
  EXPECT_NE(m.find("safety.torque_limit"), std::string::npos) << m;
  EXPECT_NE(m.find("nominal plant"), std::string::npos) << m;
}

TEST(ConfigReaderSense, RbfWithTheFlightStructureAndDoubleSignsAreRefused) {
  const std::string rbf = resealed(slurp(kFlightFile), [](std::string& line) {
    if (line == "use_rbf = false") line = "use_rbf = true";
    return true;
  });
  EXPECT_NE(message_of([&] { fs::parse_controller_config_text(rbf, "rbf.cfg"); }).find("use_rbf = true with structure"),
            std::string::npos);
  for (const char* value : {"+-1", "+-1.0", "-+1", "++1"}) {
    const std::string text = resealed(slurp(kHybridFile), [&](std::string& line) {
      if (line.rfind("kp =", 0) == 0) line = std::string("kp = 1 1 ") + value;
      return true;
    });
    const std::string m = message_of([&] { fs::parse_controller_config_text(text, "sign.cfg"); });
    EXPECT_NE(m.find("is not a number"), std::string::npos) << value << ": " << m;
  }
}

TEST(ConfigReaderSense, TheSafetySectionRoundTripsAndAbsentMeansNone) {
  fs::ControllerConfig c = fs::load_controller_config(kFlightFile);
  EXPECT_EQ(c.safety.torque_limit, fs::Vector3::Constant(fs::SafetyConfig::kNone));
  c.safety.torque_limit = fs::Vector3(60, 50, 40);
  c.safety.angle_bound = fs::Vector3(7, 3.5, 3.5);
  c.safety.rate_bound = fs::Vector3::Constant(20);
  c.safety.modal_bound = 0.2;
  c.safety.modal_rate_bound = 3;
  c.safety.tracking_error = 1e-3;
  c.safety.t_settle = 4;
  c.safety.diverged_error = 0.5;
  c.safety.diverged_torque = 1e3;
  c.safety.time_tolerance = 0.1;
  std::ostringstream os;
  fs::write_controller_config(c, os);
  const fs::ControllerConfig back = fs::parse_controller_config_text(os.str(), "safety.cfg");
  EXPECT_EQ(back.safety.torque_limit, c.safety.torque_limit);
  EXPECT_EQ(back.safety.angle_bound, c.safety.angle_bound);
  EXPECT_EQ(back.safety.rate_bound, c.safety.rate_bound);
  EXPECT_EQ(back.safety.modal_bound, c.safety.modal_bound);
  EXPECT_EQ(back.safety.modal_rate_bound, c.safety.modal_rate_bound);
  EXPECT_EQ(back.safety.tracking_error, c.safety.tracking_error);
  EXPECT_EQ(back.safety.t_settle, c.safety.t_settle);
  EXPECT_EQ(back.safety.diverged_error, c.safety.diverged_error);
  EXPECT_EQ(back.safety.diverged_torque, c.safety.diverged_torque);
  EXPECT_EQ(back.safety.time_tolerance, c.safety.time_tolerance);
  // A file without the section is written without it.
  std::ostringstream plain;
  fs::write_controller_config(fs::load_controller_config(kFlightFile), plain);
  EXPECT_EQ(plain.str().find("safety."), std::string::npos);
}

TEST(ConfigReaderSense, AFifoIsRefusedWithoutBlocking) {
  const std::string path = ::testing::TempDir() + "flexspace_fifo.cfg";
  std::remove(path.c_str());
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  fs::ControllerConfig out;
  char message[512];
  EXPECT_EQ(fs::read_controller_config(path, out, message, sizeof message), fs::Status::kBadConfig);
  EXPECT_NE(std::string(message).find("not a regular file"), std::string::npos) << message;
  std::remove(path.c_str());
}

// ---------------------------------------------------------------------------------------------
// The writer

TEST(ConfigWriter, ConcurrentWritersOfOneFileNeverCollide) {
  const std::string path = ::testing::TempDir() + "flexspace_concurrent.cfg";
  const fs::ControllerConfig a = fs::load_controller_config(kFlightFile);
  fs::ControllerConfig b = a;
  b.kp = fs::Vector3(2, 2, 2);
  std::atomic<int> failures{0};
  const auto writer = [&](const fs::ControllerConfig& c) {
    for (int i = 0; i < 200; ++i) {
      try {
        fs::save_controller_config(c, path);
      } catch (const std::exception&) {
        ++failures;
      }
    }
  };
  std::thread t1(writer, std::cref(a)), t2(writer, std::cref(b));
  t1.join();
  t2.join();
  EXPECT_EQ(failures.load(), 0);
  const fs::ControllerConfig last = fs::load_controller_config(path);  // whole, one of the two
  EXPECT_TRUE(last.kp == a.kp || last.kp == b.kp);
  std::remove(path.c_str());
}

}  // namespace
