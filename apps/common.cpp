#include "common.h"

#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/io/state_file.h"
#include "jampack/version.h"

#include <cstdio>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <iostream>
#include <mutex>
#include <sstream>

namespace jampack::app {
namespace {
const auto kStart = std::chrono::steady_clock::now();
std::string g_cmdline;
nlohmann::json g_run;  // `jampack run`: the run file and stage of the command being run
double Elapsed() {
  return Since(kStart);
}
}  // namespace

GlobalFlags& Flags() {
  static GlobalFlags f;
  return f;
}

void Log(const std::string& line) {
  if (Flags().quiet) return;
  char buf[32];
  std::snprintf(buf, sizeof buf, "[%8.2fs] ", Elapsed());
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  std::cerr << buf << line << '\n';
}

const std::string& CommandLine() { return g_cmdline; }
void SetRunStage(const nlohmann::json& run) { g_run = run; }
void SetCommandLine(const std::vector<std::string>& args) {
  g_cmdline.clear();
  for (std::size_t i = 0; i < args.size(); ++i) g_cmdline += (i ? " " : "") + args[i];
}
void SetCommandLine(int argc, char** argv) {
  g_cmdline.clear();
  for (int i = 0; i < argc; ++i) {
    if (i) g_cmdline += ' ';
    g_cmdline += argv[i];
  }
}

nlohmann::json Provenance() {
  nlohmann::json j;
  j["program"] = "jampack";
  j["version"] = kVersion;
  j["git"] = kGitDescribe;
  j["command"] = g_cmdline;
  if (!g_run.is_null()) j["run"] = g_run;
  return j;
}

nlohmann::json WithoutTimings(nlohmann::json summary) {
  for (const char* k : {"wall_seconds", "minimize_seconds", "seconds", "events_per_second", "atom_steps_per_second", "neighbor_builds"}) summary.erase(k);
  if (summary.contains("soft")) summary["soft"] = WithoutTimings(summary["soft"]);
  return summary;
}

bool LogReporter::OnProgress(const Progress& p) {
  const double t = Elapsed();
  if (p.milestone || t - last_ >= interval_s_) {
    last_ = t;
    Log(prefix_ + p.stage + ": " + p.line);
  }
  return true;
}

void WriteCsvTable(const std::string& path, const std::vector<std::string>& comments,
                   const std::vector<std::string>& columns, const std::vector<std::vector<double>>& rows) {
  for (std::size_t r = 0; r < rows.size(); ++r)
    if (rows[r].size() != columns.size()) {
      std::ostringstream m;
      m << path << ": row " << r << " has " << rows[r].size() << " values for " << columns.size() << " columns";
      throw Error(m.str());
    }
  WriteFileAtomic(path, [&](std::ostream& os) {
    for (const std::string& c : comments) os << "# " << c << "\n";
    for (std::size_t k = 0; k < columns.size(); ++k) os << (k ? "," : "") << columns[k];
    os << "\n";
    char buf[32];
    for (const auto& row : rows) {
      for (std::size_t k = 0; k < row.size(); ++k) {
        std::snprintf(buf, sizeof buf, "%.17g", row[k]);
        os << (k ? "," : "") << buf;
      }
      os << "\n";
    }
  });
}

namespace {
namespace fs = std::filesystem;

// The directory a file named `path` goes into ("." for a bare name).
fs::path ParentOf(const std::string& path) {
  const fs::path p(path);
  return p.has_parent_path() ? p.parent_path() : fs::path(".");
}

void CheckWritableDirectory(const std::string& option, const std::string& path, const fs::path& dir) {
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (!fs::exists(st)) throw Error(option + " " + path + ": directory '" + dir.string() + "' does not exist");
  if (!fs::is_directory(st)) throw Error(option + " " + path + ": '" + dir.string() + "' is not a directory");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw Error(option + " " + path + ": directory '" + dir.string() + "' is not writable");
}
}  // namespace

void CheckOutputFile(const std::string& option, const std::string& path, bool state_format) {
  if (path.empty()) throw Error(option + ": no output path given");
  std::error_code ec;
  if (fs::is_directory(fs::path(path), ec)) throw Error(option + " " + path + ": is a directory, expected a file name");
  if (!path.empty() && path.back() == '/') throw Error(option + " " + path + ": expected a file name, not a directory");
  CheckWritableDirectory(option, path, ParentOf(path));
  if (fs::exists(fs::path(path), ec) && ::access(path.c_str(), W_OK) != 0)
    throw Error(option + " " + path + ": exists and is not writable");
  if (state_format) {
    try {
      FormatFromPath(path);
    } catch (const Error& e) {
      throw Error(option + ": " + e.what());
    }
  }
}

void CheckOutputDirectory(const std::string& option, const std::string& path) {
  if (path.empty()) throw Error(option + ": no output path given");
  std::error_code ec;
  fs::path p = fs::path(path);
  const fs::file_status st = fs::status(p, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) throw Error(option + " " + path + ": exists and is not a directory");
    CheckWritableDirectory(option, path, p);
    return;
  }
  // The nearest existing parent must be a writable directory (the command creates the rest).
  fs::path parent = fs::absolute(p, ec).lexically_normal();
  while (!parent.empty() && !fs::exists(parent, ec) && parent != parent.root_path()) parent = parent.parent_path();
  CheckWritableDirectory(option, path, parent);
}

std::string FailedPath(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash) || dot == 0 ||
      (slash != std::string::npos && dot == slash + 1))
    return path + ".failed";
  return path.substr(0, dot) + ".failed" + path.substr(dot);
}

std::string WriteFailedState(const State& state, const std::string& output) {
  if (output.empty()) return "";
  const std::string path = FailedPath(output);
  try {
    WriteState(state, path, FormatFromPath(path));
  } catch (const Error& e) {
    Log(std::string("the failed run's last state was not written: ") + e.what());
    return "; no output written (" + output + " not touched)";
  }
  Log("wrote " + path + " (the failed run's last state; " + output + " not touched)");
  return "; the last state was written to " + path + " (" + output + " not touched)";
}

void CheckParticleCount(const std::string& option, long long n) {
  char buf[320];
  if (n <= 0 || n > limits::kMaxParticles) {
    std::snprintf(buf, sizeof buf, "%s must be a number of spheres in [1, %lld] (got %lld)", option.c_str(),
                  static_cast<long long>(limits::kMaxParticles), n);
    throw Error(buf);
  }
  const double need = double(n) * limits::kGenerateBytesPerParticle;
  const double have = double(limits::PhysicalMemoryBytes());
  if (have > 0.0 && need > 0.8 * have) {
    std::snprintf(buf, sizeof buf,
                  "%s %lld needs about %.3g GB of memory (%.0f bytes per sphere), more than 80%% of this machine's "
                  "%.3g GB",
                  option.c_str(), n, need / 1e9, limits::kGenerateBytesPerParticle, have / 1e9);
    throw Error(buf);
  }
}

std::string FirstDifference(const nlohmann::json& was, const nlohmann::json& now) {
  for (auto it = now.begin(); it != now.end(); ++it)
    if (!was.contains(it.key()) || was[it.key()] != it.value())
      return it.key() + ": " + (was.contains(it.key()) ? was[it.key()].dump() : "(unset)") + " -> " + it.value().dump();
  for (auto it = was.begin(); it != was.end(); ++it)
    if (!now.contains(it.key())) return it.key() + ": " + it.value().dump() + " -> (unset)";
  return {};
}

void RequirePositiveIfGiven(const CLI::Option* option, double value, const std::string& unit) {
  if (option == nullptr || option->count() == 0) return;
  if (!(value > 0.0) || !std::isfinite(value)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", value);
    throw Error(option->get_name() + " must be a finite value > 0" + (unit.empty() ? "" : " [" + unit + "]") +
                " (got " + buf + "; leave the option out for none)");
  }
}

void RemoveStaleTemporaries(const std::string& path) {
  std::error_code ec;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string prefix = p.filename().string() + ".tmp.";
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().filename().string().rfind(prefix, 0) == 0) stale.push_back(e.path());
  for (const fs::path& f : stale) fs::remove(f, ec);
}

namespace {
std::string KeyHex(std::uint64_t key) {
  char hex[20];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(key));
  return hex;
}
}  // namespace

std::string DirectoryMinimizationCache::Path(std::uint64_t key) const {
  return (fs::path(dir_) / ("min-" + KeyHex(key) + ".jpk")).string();
}

bool DirectoryMinimizationCache::Lookup(std::uint64_t key, Packing& packing, MinimizerSummary& summary) {
  const std::string path = Path(key);
  std::error_code ec;
  if (!fs::exists(path, ec)) return false;
  try {
    const State st = ReadStateFile(path);
    const nlohmann::json& m = st.meta.at("minimization");
    if (m.at("key").get<std::string>() != KeyHex(key) || m.at("version").get<std::string>() != kVersion ||
        m.at("git").get<std::string>() != kGitDescribe)
      return false;
    if (st.packing.size() != packing.size() || st.packing.radius != packing.radius) return false;
    MinimizerSummary s = MinimizerSummaryFromJson(m.at("summary"));
    packing.position = st.packing.position;
    packing.box = st.packing.box;
    summary = std::move(s);
  } catch (const std::exception&) {
    return false;  // unreadable or damaged: redo it
  }
  ++hits_;
  return true;
}

void DirectoryMinimizationCache::Store(std::uint64_t key, const Packing& packing, const MinimizerSummary& summary) {
  State st;
  st.packing = packing;
  st.meta = {{"minimization",
              {{"key", KeyHex(key)}, {"version", kVersion}, {"git", kGitDescribe}, {"summary", MinimizerSummaryToJson(summary)}}}};
  WriteStateFile(st, Path(key));
  ++stores_;
}

std::size_t DirectoryMinimizationCache::Entries() const {
  std::size_t n = 0;
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) return 0;
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("min-", 0) == 0 && e.path().extension() == ".jpk") ++n;
  }
  return n;
}

nlohmann::json DirectoryMinimizationCache::RunProvenance(bool resume) const {
  const std::string path = (fs::path(dir_) / "provenance.json").string();
  if (resume) {
    std::ifstream in(path);
    nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (j.is_object() && j.contains("command")) return j;
  }
  nlohmann::json j = Provenance();
  WriteFileAtomic(path, [&](std::ostream& out) { out << j.dump() << "\n"; });
  return j;
}

void DirectoryMinimizationCache::Remove() const {
  std::error_code ec;
  std::vector<fs::path> files;  // entries, provenance.json, and temporaries a killed run left
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("min-", 0) == 0 || name.rfind("provenance.json", 0) == 0) files.push_back(e.path());
  }
  for (const fs::path& f : files) fs::remove(f, ec);
  if (fs::is_empty(dir_, ec)) fs::remove(dir_, ec);
}

void RemoveWithTemporaries(const std::string& path) {
  std::error_code ec;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string name = p.filename().string(), tmp = name + ".tmp.";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string f = e.path().filename().string();
    if (f == name || f.rfind(tmp, 0) == 0) files.push_back(e.path());
  }
  for (const fs::path& f : files) fs::remove(f, ec);
}

bool CheckCheckpointDirectory(const std::string& dir, bool resume, const std::string& output) {
  if (dir.empty()) {
    if (resume) throw Error("--resume needs --checkpoint DIR (the directory of the interrupted run)");
    return false;
  }
  CheckOutputDirectory("--checkpoint", dir);
  CheckCheckpointIsNotOutput(dir, output);
  return true;
}

void CheckCheckpointIsNotOutput(const std::string& checkpoint, const std::string& output) {
  std::error_code ec;
  if (!output.empty() && fs::absolute(output, ec).lexically_normal() == fs::absolute(checkpoint, ec).lexically_normal())
    throw Error("--checkpoint " + checkpoint + ": must differ from -o");
}

void CheckCheckpointFile(const std::string& path, const std::string& output) {
  if (FormatFromPath(path) != FileFormat::kNative)
    throw Error("--checkpoint " + path + ": must be a .jpk file (the native format keeps every bit, "
                "which a bit-exact --resume needs)");
  CheckOutputFile("--checkpoint", path);
  CheckCheckpointIsNotOutput(path, output);
}

void CreateCheckpointDirectory(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error("--checkpoint " + dir + ": cannot create the directory (" + ec.message() + ")");
}

void CheckpointFileWriter::OnCheckpoint(const State& snapshot) {
  if (path_.empty()) return;
  State s = snapshot;
  if (annotate_) annotate_(s.meta);
  WriteState(s, path_, FileFormat::kNative);
  Log("checkpoint written to " + path_);
}

void PrepareMinimizationCheckpoint(const std::string& dir, bool resume, const std::string& output) {
  if (!CheckCheckpointDirectory(dir, resume, output)) return;
  std::error_code ec;
  const std::size_t n = DirectoryMinimizationCache(dir).Entries();
  if (resume && !fs::is_directory(dir, ec)) throw Error("--resume: " + dir + ": no checkpoint to resume from");
  if (!resume && n > 0)
    throw Error("--checkpoint " + dir + ": holds " + std::to_string(n) +
                " finished minimisations of an earlier run; add --resume to continue it (they are reused only where "
                "the input and the options match bit for bit), or remove the directory");
  CreateCheckpointDirectory(dir);
}

void WriteDosTable(const std::string& path, const jampack::VibrationalSpectrum& v,
                   const std::vector<std::string>& comment) {
  jampack::WriteFileAtomic(path, [&](std::ostream& out) {
    for (const std::string& c : comment) out << "# " << c << "\n";
    out << "omega_lo_rad_s,omega_hi_rad_s,dos_s_per_rad\n";
    char line[128];
    for (std::size_t k = 0; k < v.dos.size(); ++k) {
      std::snprintf(line, sizeof line, "%.9g,%.9g,%.9g\n", v.bin_edges[k], v.bin_edges[k + 1], v.dos[k]);
      out << line;
    }
  });
}

}  // namespace jampack::app
