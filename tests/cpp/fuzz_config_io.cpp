// Mutation fuzzer of the controller-file reader, run under AddressSanitizer + UBSan in CI.
//
//   flexspace_fuzz_config_io [--seconds S] [--seed N] [FILE...]
//
// Seeds: files written by the C++ writer for every controller kind, every trajectory kind and
// n_modes 1..12 (plus any FILE given). Each iteration mutates a seed's content (byte flips,
// deletions, insertions of awkward tokens and bytes, line duplication / removal / swaps,
// numbers replaced by extreme ones, truncation) or, half of the time, its structure (parsed into
// keys and value lists: a key dropped, a value list cut short, lengthened, reversed, sorted
// backwards, negated or filled with extreme numbers, values moved between keys, words switched,
// known keys added with awkward values), and most of the time reseals it with a valid end
// marker so that the mutation reaches the parser behind the checksum. Properties checked:
//   - the reader returns or throws std::invalid_argument, nothing else (no crash, no other
//     exception: the sanitizers report memory errors and undefined behaviour);
//   - the error-code reader (read_controller_config_text) agrees with the throwing one: the same
//     files accepted, the same message for the others;
//   - a file the reader accepts builds a Controller whose first step at the trajectory's t = 0
//     state returns kOk (or a monitor verdict) with a finite torque ("a file that loads runs").
// Exit status 0 when every iteration held, 1 otherwise (with the offending input in
// fuzz_config_io_failure.cfg).
//
// Built with -DFLEXSPACE_LIBFUZZER and clang -fsanitize=fuzzer,address,undefined, the same
// file is a libFuzzer target (LLVMFuzzerTestOneInput); the plain driver below needs no clang.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexspace/control/config_io.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

std::string g_failure;

//! Runs one input through the reader; false when a property is violated.
bool check_one(const std::string& text, bool* accepted = nullptr) {
  fs::ControllerConfig c, by_code;
  if (accepted) *accepted = false;
  char message[2048];
  const fs::Status code = fs::read_controller_config_text(text, "fuzz.cfg", by_code, message, sizeof message);
  try {
    c = fs::parse_controller_config_text(text, "fuzz.cfg");
  } catch (const std::invalid_argument& e) {
    // Refused with the reader's error: fine, if the error-code reader says the same.
    const std::string thrown = std::string(e.what()).substr(0, sizeof message - 1);
    if (code != fs::Status::kBadConfig || thrown != message) {
      g_failure = "the error-code reader disagrees: '" + thrown + "' thrown, '" + message + "' returned";
      return false;
    }
    return true;
  } catch (const std::exception& e) {
    g_failure = std::string("unexpected exception type: ") + e.what();
    return false;
  }
  if (code != fs::Status::kOk) {
    g_failure = std::string("the error-code reader refuses a file the throwing one accepts: ") + message;
    return false;
  }
  try {
    const int n = c.nominal.params.n_modes;
    fs::Controller controller(c, n);
    fs::TrajectorySample d;
    c.trajectory.evaluate(0.0, d);
    fs::VectorX q = fs::VectorX::Zero(fs::kNumRigid + n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
    q.head<3>() = d.position;
    qd.head<3>() = d.velocity;
    fs::ControllerOutput out;
    const double period = c.structure == fs::ControlStructure::kObserverLqr ? c.observer_lqr.period : 1e-3;
    const fs::Status s = controller.step(0.0, q, qd, d.acceleration, period, out);
    if ((s != fs::Status::kOk && !fs::is_monitor_status(s)) || !out.tau.allFinite()) {
      g_failure = std::string("accepted file does not run: ") + fs::to_string(s);
      return false;
    }
    if (accepted) *accepted = true;
  } catch (const std::exception& e) {
    g_failure = std::string("accepted file does not build a Controller: ") + e.what();
    return false;
  }
  return true;
}

std::string without_end(const std::string& text) {
  if (text.size() < 2) return text;
  const std::size_t last = text.rfind('\n', text.size() - 2);
  return last == std::string::npos ? text : text.substr(0, last + 1);
}

std::string reseal(std::string content) {
  if (content.empty() || content.back() != '\n') content += '\n';
  return content + fs::controller_config_end_line(content);
}

std::string written(const fs::ControllerConfig& c) {
  std::ostringstream os;
  fs::write_controller_config(c, os);
  return os.str();
}

std::vector<std::string> seeds() {
  std::vector<std::string> out;
  for (int n = 1; n <= fs::kMaxModes; ++n) {
    out.push_back(written(fs::testing::computed_torque_config(n)));
    out.push_back(written(fs::testing::rbf_config(n, 5)));
    fs::ControllerConfig h = fs::testing::hybrid_rbf_config(n, 3);
    out.push_back(written(h));
    h.hybrid.schedule_theta1 = {1.0, 2.0};
    h.hybrid.schedule_theta2 = {-1.0};
    const std::vector<double> one = h.hybrid.K_F;
    h.hybrid.K_F.insert(h.hybrid.K_F.end(), one.begin(), one.end());
    h.rbf.bound = fs::WeightBound::kProjection;
    h.rbf.max_weight_norm = 5.0;
    out.push_back(written(h));
  }
  fs::ControllerConfig c = fs::testing::computed_torque_config(2);
  fs::QuinticSpec q;
  q.goal = fs::Vector3(0.0, 2.0, -1.0);
  c.trajectory = fs::DesiredTrajectory::quintic(q);
  out.push_back(written(c));
  c.trajectory = fs::DesiredTrajectory::constant(fs::Vector3(0.0, 1.5, -0.5));
  out.push_back(written(c));
  fs::TableSpec t;
  t.time = {0.0, 1.0, 2.5};
  t.position.assign(3, fs::Vector3(0.1, 1.5, -0.5));
  t.velocity.assign(3, fs::Vector3::Zero());
  t.acceleration.assign(3, fs::Vector3::Zero());
  c.trajectory = fs::DesiredTrajectory::table(t);
  out.push_back(written(c));
  return out;
}

class Mutator {
 public:
  explicit Mutator(std::uint64_t seed) : rng_(seed) {}

  std::string mutate(std::string s) {
    const int rounds = 1 + static_cast<int>(below(4));
    for (int r = 0; r < rounds; ++r) s = once(std::move(s));
    return s;
  }
  bool chance(double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < p; }

 private:
  std::size_t below(std::size_t n) { return n == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_); }

  std::string once(std::string s) {
    static const char* const tokens[] = {"nan", "inf", "-inf", "1e308", "-1e308", "1e-310", "0", "-0", "-1",
                                         "2147483648", "999999999999", "\\", "#", "=", " = ", "\n", "\r", "\t",
                                         "\\\n", "true", "false", "end = fnv1a64 0000000000000000\n", "1e", ".",
                                         "+", "0x10", "trajectory = table\n", "use_rbf = true\n",
                                         "hybrid.enabled = true\n", "nominal.n_modes = 6\n", "rbf.n_nodes = 512\n"};
    static const char* const numbers[] = {"1e300", "1e-300", "1e12", "1e-12", "0", "-1", "nan", "4.9e-324",
                                          "1.7976931348623157e308", "7", "0.5"};
    const std::size_t n = s.size();
    switch (below(8)) {
      case 0:  // flip a byte
        if (n) s[below(n)] = static_cast<char>(below(256));
        break;
      case 1: {  // delete a range
        if (n) {
          const std::size_t at = below(n);
          s.erase(at, 1 + below(std::min<std::size_t>(64, n - at)));
        }
        break;
      }
      case 2:  // insert a token
        s.insert(below(n + 1), tokens[below(sizeof tokens / sizeof *tokens)]);
        break;
      case 3: {  // replace a number-looking token by an extreme one
        std::size_t at = below(n + 1);
        at = s.find_first_of("0123456789", at);
        if (at == std::string::npos) break;
        std::size_t end = s.find_first_of(" \n", at);
        if (end == std::string::npos) end = n;
        s.replace(at, end - at, numbers[below(sizeof numbers / sizeof *numbers)]);
        break;
      }
      case 4:
      case 5: {  // line operations: duplicate, delete, swap with the next
        std::vector<std::string> lines;
        std::istringstream is(s);
        std::string line;
        while (std::getline(is, line)) lines.push_back(line);
        if (lines.empty()) break;
        const std::size_t i = below(lines.size());
        const std::size_t op = below(3);
        if (op == 0) lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), lines[i]);
        if (op == 1) lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(i));
        if (op == 2 && i + 1 < lines.size()) std::swap(lines[i], lines[i + 1]);
        s.clear();
        for (const std::string& l : lines) s += l + "\n";
        break;
      }
      case 6:  // truncate
        s.resize(below(n + 1));
        break;
      default:  // random bytes
        for (std::size_t k = 0, m = 1 + below(8); k < m; ++k) s.insert(below(s.size() + 1), 1, static_cast<char>(below(256)));
        break;
    }
    return s;
  }

 public:
  //! Structure-aware: the content (no end marker) as entries `key = v1 v2 ...`, mutated as
  //! entries, written back one entry per line.
  std::string mutate_structure(const std::string& content) {
    std::vector<std::pair<std::string, std::vector<std::string>>> entries;
    std::istringstream is(content);
    std::string line, pending;
    while (std::getline(is, line)) {
      const std::size_t hash = line.find('#');
      if (hash != std::string::npos) line.erase(hash);
      pending += line;
      if (!pending.empty() && pending.back() == '\\') {  // continued on the next line
        pending.back() = ' ';
        continue;
      }
      const std::size_t eq = pending.find('=');
      if (eq != std::string::npos) {
        std::string key = pending.substr(0, eq);
        key.erase(key.find_last_not_of(" \t") + 1);
        key.erase(0, key.find_first_not_of(" \t"));
        std::istringstream vs(pending.substr(eq + 1));
        std::vector<std::string> values;
        for (std::string v; vs >> v;) values.push_back(v);
        entries.emplace_back(key, values);
      }
      pending.clear();
    }
    if (entries.size() < 2) return content;
    static const char* const extremes[] = {"1e300", "-1e300", "1e-300", "0", "-0", "nan", "inf", "-1", "+-1",
                                           "1e12", "-1e12", "2300", "0.5", "100", "-100", "1e-7"};
    static const char* const words[] = {"paper", "observer_lqr", "true", "false", "commanded", "nominal_now",
                                        "projection", "sigma", "none", "table", "quintic", "constant", "sinusoid"};
    static const char* const extra_keys[] = {
        "observer_lqr.schedule_theta1", "observer_lqr.schedule_theta2", "hybrid.schedule_theta1",
        "hybrid.schedule_theta2", "safety.torque_limit", "safety.angle_bound", "safety.rate_bound",
        "safety.modal_bound", "safety.tracking_error", "safety.t_settle", "safety.time_tolerance",
        "safety.diverged_torque", "observer_lqr.period", "observer_lqr.observer_gain", "start_blend", "use_rbf",
        "structure", "rbf.initial_weights", "trajectory.time"};
    const int rounds = 1 + static_cast<int>(below(3));
    for (int r = 0; r < rounds; ++r) {
      auto& [key, values] = entries[1 + below(entries.size() - 1)];  // never the format line
      switch (below(10)) {
        case 0:  // drop the key
          entries.erase(std::find_if(entries.begin(), entries.end(), [&](const auto& e) { return &e.first == &key; }));
          break;
        case 1:  // cut the value list short: anywhere, or to an exact fraction (one node of a schedule)
          if (chance(0.5) && values.size() > 1) {
            std::vector<std::size_t> divisors;
            for (std::size_t d = 2; d <= values.size(); ++d)
              if (values.size() % d == 0) divisors.push_back(d);
            values.resize(values.size() / divisors[below(divisors.size())]);
          } else {
            values.resize(below(values.size() + 1));
          }
          break;
        case 2:  // lengthen it
          if (!values.empty()) {
            for (std::size_t k = 0, m = 1 + below(2 * values.size()); k < m; ++k) values.push_back(values[below(values.size())]);
          }
          break;
        case 3:  // reverse (a decreasing axis), or repeat one value (a duplicated knot)
          if (chance(0.5)) {
            std::reverse(values.begin(), values.end());
          } else if (values.size() > 1) {
            values[1] = values[0];
          }
          break;
        case 4:  // negate every number (a negated gain)
          for (std::string& v : values) v = v.empty() ? v : v[0] == '-' ? v.substr(1) : "-" + v;
          break;
        case 5:  // one value extreme
          if (!values.empty()) values[below(values.size())] = extremes[below(sizeof extremes / sizeof *extremes)];
          break;
        case 6: {  // the values of another key
          const auto& other = entries[1 + below(entries.size() - 1)];
          values = other.second;
          break;
        }
        case 7:  // another word
          values = {words[below(sizeof words / sizeof *words)]};
          break;
        case 8: {  // a known key added (or replaced) with a plausible-looking or awkward value
          const std::string k = extra_keys[below(sizeof extra_keys / sizeof *extra_keys)];
          std::vector<std::string> v;
          for (std::size_t i = 0, m = below(8); i < m; ++i) {
            v.push_back(chance(0.5) ? std::to_string(static_cast<double>(below(2000)) / 100.0 - 5.0)
                                    : extremes[below(sizeof extremes / sizeof *extremes)]);
          }
          entries.erase(std::remove_if(entries.begin(), entries.end(), [&](const auto& e) { return e.first == k; }),
                        entries.end());
          entries.emplace_back(k, v);
          break;
        }
        default:  // move the entry elsewhere (order must not matter)
          std::swap(entries[1 + below(entries.size() - 1)], entries[1 + below(entries.size() - 1)]);
          break;
      }
      if (entries.size() < 2) break;
    }
    std::string out;
    for (const auto& [key, values] : entries) {
      out += key + " =";
      for (const std::string& v : values) out += " " + v;
      out += "\n";
    }
    return out;
  }

 private:
  std::mt19937_64 rng_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string raw(reinterpret_cast<const char*>(data), size);
  // Odd first byte: reseal, so that the mutation is judged by the parser behind the checksum.
  const std::string text = size > 0 && (data[0] & 1) ? reseal(without_end(raw.substr(1))) : raw;
  if (!check_one(text)) {
    std::fprintf(stderr, "fuzz_config_io: %s\n", g_failure.c_str());
    std::abort();
  }
  return 0;
}

#ifndef FLEXSPACE_LIBFUZZER
int main(int argc, char** argv) {
  double seconds = 60.0;
  std::uint64_t seed = 20261215;
  std::vector<std::string> corpus = seeds();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      std::ifstream in(a, std::ios::binary);
      if (!in) {
        std::fprintf(stderr, "%s: cannot open\n", a.c_str());
        return 2;
      }
      corpus.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
  }
  // The seeds themselves must load.
  for (const std::string& s : corpus) {
    if (!check_one(s)) {
      std::fprintf(stderr, "seed does not hold: %s\n", g_failure.c_str());
      return 1;
    }
  }
  Mutator m(seed);
  const auto t0 = std::chrono::steady_clock::now();
  long iterations = 0, accepted = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < seconds) {
    const std::string& base = corpus[static_cast<std::size_t>(iterations) % corpus.size()];
    std::string text;
    if (m.chance(0.5)) {  // structure-aware: always resealed, so the semantic checks are what is tested
      text = reseal(m.mutate_structure(without_end(base)));
    } else {
      text = m.mutate(m.chance(0.9) ? without_end(base) : base);
      if (m.chance(0.85)) text = reseal(text);
    }
    ++iterations;
    bool ok = false;
    if (!check_one(text, &ok)) {
      std::ofstream("fuzz_config_io_failure.cfg", std::ios::binary) << text;
      std::fprintf(stderr, "iteration %ld: %s (input in fuzz_config_io_failure.cfg)\n", iterations,
                   g_failure.c_str());
      return 1;
    }
    accepted += ok ? 1 : 0;
  }
  std::printf("fuzz_config_io: %ld inputs in %.0f s, %ld accepted (each built and stepped finitely), the rest refused "
              "with std::invalid_argument; no crash, no sanitizer report\n",
              iterations, seconds, accepted);
  return 0;
}
#endif
