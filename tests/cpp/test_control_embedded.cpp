// The embeddable controller flexspace::control on its own, as a flight build uses it: error-code
// entry points only, so that it builds and runs with -fno-exceptions -fno-rtti (preset
// no-exceptions, .ci/run). No GoogleTest (its prebuilt library assumes exceptions and RTTI): a
// failed check prints the line and the run exits non-zero.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "flexspace/control/config_io.hpp"
#include "flexspace/control/controller.hpp"

namespace fs = flexspace;

namespace {

int failures = 0;

#define CHECK(cond)                                                    \
  do {                                                                 \
    if (!(cond)) {                                                     \
      std::fprintf(stderr, "%s:%d: CHECK(%s)\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                      \
    }                                                                  \
  } while (0)

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// The file without its end marker, `line_edit` applied to every line, resealed.
template <class Edit>
std::string resealed(const std::string& text, Edit line_edit) {
  std::istringstream in(text);
  std::string line, content;
  while (std::getline(in, line)) {
    if (line.rfind("end = fnv1a64 ", 0) == 0) break;
    if (line_edit(line)) content += line + "\n";
  }
  return content + fs::controller_config_end_line(content);
}

bool has(const char* message, const char* part) { return std::strstr(message, part) != nullptr; }

const std::string kFlightFile = std::string(FLEXSPACE_EXAMPLES_DIR) + "/flight_n2.cfg";

void reads_the_flight_file_and_steps_it() {
  fs::ControllerConfig config;
  char message[1024] = "unset";
  CHECK(fs::read_controller_config(kFlightFile, config, message, sizeof message) == fs::Status::kOk);
  CHECK(message[0] == '\0');
  std::optional<fs::Controller> controller;
  CHECK(fs::Controller::create(config, 2, controller, message, sizeof message) == fs::Status::kOk);
  if (!controller) return;
  const double T = config.observer_lqr.period;
  fs::TrajectorySample d;
  fs::VectorX q = fs::VectorX::Zero(5), qd = fs::VectorX::Zero(5);
  fs::ControllerOutput out;
  for (int k = 0; k < 100; ++k) {
    controller->desired_at(k * T);
    config.trajectory.evaluate(k * T, d);
    q.head<3>() = d.position;
    qd.head<3>() = d.velocity;
    CHECK(controller->step(k * T, q, qd, fs::Vector3::Zero(), T, out) == fs::Status::kOk);
  }
  CHECK(out.tau.allFinite());
  // A clock that goes backwards is refused, and refused without touching the state.
  const long samples = controller->state().samples;
  CHECK(controller->step(98 * T, q, qd, fs::Vector3::Zero(), T, out) == fs::Status::kBadTime);
  CHECK(out.tau.isZero());
  CHECK(controller->state().samples == samples);
}

void refuses_bad_files_with_a_message() {
  const std::string text = slurp(kFlightFile);
  char message[1024];
  fs::ControllerConfig config;
  // One schedule axis gone and the gain cut to 39 numbers: once a segfault, now a refusal.
  const std::string lone_axis = resealed(text, [](std::string& line) {
    if (line.rfind("observer_lqr.schedule_theta2", 0) == 0) return false;
    if (line.rfind("observer_lqr.K =", 0) == 0) {
      std::istringstream in(line.substr(16));
      std::string kept = "observer_lqr.K =", token;
      for (int i = 0; i < 39 && in >> token; ++i) kept += " " + token;
      line = kept;
    }
    return line.rfind("                 ", 0) != 0;  // the K continuation lines
  });
  CHECK(fs::read_controller_config_text(lone_axis, "lone_axis", config, message, sizeof message) ==
        fs::Status::kBadConfig);
  CHECK(has(message, "schedule_theta2"));
  // Every gain negated: integrity holds, sense does not.
  const std::string negated = resealed(text, [](std::string& line) {
    const bool first = line.rfind("observer_lqr.K =", 0) == 0;
    if (!first && line.rfind("                 ", 0) != 0) return true;
    std::istringstream in(first ? line.substr(16) : line);
    std::string out = first ? "observer_lqr.K =" : "                ", token;
    while (in >> token) {
      if (token != "\\") token = token[0] == '-' ? token.substr(1) : "-" + token;
      out += " " + token;
    }
    line = out;
    return true;
  });
  CHECK(fs::read_controller_config_text(negated, "negated", config, message, sizeof message) ==
        fs::Status::kBadConfig);
  CHECK(has(message, "spectral radius"));
  CHECK(fs::read_controller_config("/nonexistent/flexspace.cfg", config, message, sizeof message) ==
        fs::Status::kBadConfig);
  CHECK(has(message, "cannot open"));
  // A message buffer too small is truncated, never overrun.
  char tiny[8];
  CHECK(fs::read_controller_config_text("", "empty", config, tiny, sizeof tiny) == fs::Status::kBadConfig);
  CHECK(std::strlen(tiny) == 7);
}

void refuses_bad_configurations_without_throwing() {
  fs::ControllerConfig config;
  char message[1024];
  CHECK(fs::read_controller_config(kFlightFile, config, message, sizeof message) == fs::Status::kOk);
  std::optional<fs::Controller> controller;
  fs::ControllerConfig bad = config;
  bad.observer_lqr.observer_gain = -5.0;
  CHECK(fs::Controller::create(bad, 2, controller, message, sizeof message) == fs::Status::kBadConfig);
  CHECK(!controller);
  CHECK(has(message, "observer_gain"));
  bad = config;
  bad.observer_lqr.period = std::nan("");
  CHECK(fs::Controller::create(bad, 2, controller, message, sizeof message) == fs::Status::kBadConfig);
  CHECK(has(message, "period"));
  bad = config;
  bad.safety.time_tolerance = 2.0;
  CHECK(fs::Controller::create(bad, 2, controller, message, sizeof message) == fs::Status::kBadConfig);
  CHECK(has(message, "time_tolerance"));
}

}  // namespace

// The output-feedback file of the arm as built, edited by hand and resealed: integrity holds, and
// the reader compares the design with the file's own plant and refuses.
void refuses_an_output_feedback_file_with_an_absurd_plant_or_negated_gains() {
  const std::string text = slurp(std::string(FLEXSPACE_EXAMPLES_DIR) + "/flight_realistic_n2.cfg");
  char message[1024];
  fs::ControllerConfig config;
  CHECK(fs::read_controller_config_text(text, "intact", config, message, sizeof message) == fs::Status::kOk);
  CHECK(std::isfinite(config.output_feedback.design_point[0]));
  const std::string heavy = resealed(text, [](std::string& line) {
    if (line.rfind("nominal.m1 =", 0) == 0) line = "nominal.m1 = 2300.0";
    return true;
  });
  CHECK(fs::read_controller_config_text(heavy, "heavy", config, message, sizeof message) == fs::Status::kBadConfig);
  CHECK(has(message, "not the one-period map of the file's nominal plant (m1 = 2300 kg"));
  const std::string negated = resealed(text, [](std::string& line) {
    static bool in_gain = false;
    const bool first = line.rfind("output_feedback.K =", 0) == 0;
    if (!first && !(in_gain && line.rfind("                    ", 0) == 0)) {
      in_gain = false;
      return true;
    }
    in_gain = true;
    std::istringstream in(first ? line.substr(19) : line);
    std::string out = first ? "output_feedback.K =" : "                   ", token;
    while (in >> token) {
      if (token != "\\") token = token[0] == '-' ? token.substr(1) : "-" + token;
      out += " " + token;
    }
    line = out;
    return true;
  });
  CHECK(negated != text);
  CHECK(fs::read_controller_config_text(negated, "negated", config, message, sizeof message) ==
        fs::Status::kBadConfig);
  CHECK(has(message, "output_feedback.K: the LQR loop"));
}

int main() {
  reads_the_flight_file_and_steps_it();
  refuses_bad_files_with_a_message();
  refuses_bad_configurations_without_throwing();
  refuses_an_output_feedback_file_with_an_absurd_plant_or_negated_gains();
  if (failures == 0) std::printf("flexspace_test_control_embedded: all checks passed\n");
  return failures == 0 ? 0 : 1;
}
