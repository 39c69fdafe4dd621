#include "common.h"

#include "jampack/version.h"

#include <cstdio>
#include <ctime>
#include <iostream>
#include <mutex>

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

}  // namespace jampack::app
