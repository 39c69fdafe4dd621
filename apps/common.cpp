#include "common.h"

#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "jampack/version.h"

#include <cstdio>
#include <ctime>
#include <iostream>
#include <mutex>
#include <sstream>

namespace jampack::app {
namespace {
const auto kStart = std::chrono::steady_clock::now();
std::string g_cmdline;
double Elapsed() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - kStart).count();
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
  return j;
}

nlohmann::json WithoutTimings(nlohmann::json summary) {
  for (const char* k : {"wall_seconds", "events_per_second"}) summary.erase(k);
  if (summary.contains("soft")) summary["soft"] = WithoutTimings(summary["soft"]);
  return summary;
}

bool LogReporter::OnProgress(const Progress& p) {
  const double t = Elapsed();
  if (t - last_ >= interval_s_) {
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

}  // namespace jampack::app
