#pragma once
// Helpers shared by the subcommands: logging to stderr, the JSON summary on stdout, provenance.
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/soft/minimization_cache.h"
#include "jampack/stiffness/modes.h"

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace jampack::app {

// One number in printf format `format` (e.g. "%.6g").
inline std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// Human log line on stderr, prefixed with the elapsed wall time (thread-safe: whole lines).
void Log(const std::string& line);
// Global flags every subcommand honours.
struct GlobalFlags {
  bool quiet = false;  // --quiet: no log lines (errors are still printed)
};
GlobalFlags& Flags();

// The command line as typed (for provenance headers).
const std::string& CommandLine();
void SetCommandLine(int argc, char** argv);
void SetCommandLine(const std::vector<std::string>& args);
// `jampack run`: {"file", "sha256" or text, "stage", ...} recorded by Provenance() as "run".
void SetRunStage(const nlohmann::json& run);

// Provenance block stored in every output's header: program, version, command line, time.
nlohmann::json Provenance();

// A summary without its timing fields (wall_seconds, events_per_second), for file headers: the
// same seed and build must give byte-identical files.
nlohmann::json WithoutTimings(nlohmann::json summary);

// A CSV table, written atomically: each comment line prefixed "# ", then the column names (units
// in brackets, e.g. "r [m]"), then the rows at full double precision (17 significant digits).
// Error if a row's length differs from the number of columns.
void WriteCsvTable(const std::string& path, const std::vector<std::string>& comments,
                   const std::vector<std::string>& columns, const std::vector<std::vector<double>>& rows);

// Up-front checks of the paths a command will write (before any computation, so that a typo
// does not cost a whole run). Each throws jampack::Error naming the option, e.g.
// "-o out/x.jpk: directory 'out' does not exist".
//  - CheckOutputFile: the file's directory exists, is a directory and is writable; the path is
//    not a directory itself; with `state_format` its extension names a state format
//    (io/formats.h FormatFromPath).
//  - CheckOutputDirectory: a directory the command creates or fills: it is a directory if it
//    exists, and it (or its nearest existing parent) is writable.
void CheckOutputFile(const std::string& option, const std::string& path, bool state_format = true);
void CheckOutputDirectory(const std::string& option, const std::string& path);

// Where a failed run puts its partial result instead of the requested output (never replaced
// by a failed run): "run/out.jpk" -> "run/out.failed.jpk", "out" -> "out.failed".
std::string FailedPath(const std::string& path);
// Writes the partial result of a failed run to FailedPath(output) in the output's format and
// returns the text to append to the error ("; the last state was written to X (OUT not
// touched)"), or "" without an output; a state that cannot be written (non-finite values after
// a blow-up) is skipped with a log line.
std::string WriteFailedState(const jampack::State& state, const std::string& output);

// An option given on the command line with a value <= 0 (or not finite) where only a positive
// value has a meaning (0 is not "not given"): Error "--pressure must be > 0 [Pa] (got 0)".
void RequirePositiveIfGiven(const CLI::Option* option, double value, const std::string& unit);

// The first top-level key whose value differs between two option objects, as "key: A -> B"
// ("(unset)" for a missing side); "" when they are equal. For the refusals of --resume.
std::string FirstDifference(const nlohmann::json& was, const nlohmann::json& now);

// --n of a generated packing: in [1, 2^31 - 1] and within 80 % of this machine's memory at
// limits::kGenerateBytesPerParticle per sphere (checked before anything is allocated).
void CheckParticleCount(const std::string& option, long long n);

// Prints progress lines at most every `interval_s` seconds.
class LogReporter : public Reporter {
 public:
  explicit LogReporter(double interval_s = 2.0, std::string prefix = std::string())
      : interval_s_(interval_s), prefix_(std::move(prefix)) {}
  bool OnProgress(const Progress& p) override;

 private:
  double interval_s_;
  std::string prefix_;  // e.g. "seed 3: " when several runs log at once
  double last_ = -1e30;
};

// Progress and checkpoints to two reporters (the log and a caller's, e.g. the Python module's
// callback; either may be null); the run goes on only while both say so.
class TeeReporter : public Reporter {
 public:
  TeeReporter(Reporter* first, Reporter* second) : first_(first), second_(second) {}
  bool OnProgress(const Progress& p) override {
    const bool a = first_ ? first_->OnProgress(p) : true;
    const bool b = second_ ? second_->OnProgress(p) : true;
    return a && b;
  }
  void OnCheckpoint(const State& snapshot) override {
    if (first_) first_->OnCheckpoint(snapshot);
    if (second_) second_->OnCheckpoint(snapshot);
  }

 private:
  Reporter *first_, *second_;
};

// Removes PATH.tmp.* (the temporaries of atomic writes of PATH that a killed run left behind;
// PATH itself is always whole). Used when a run that owns PATH completes or resumes.
void RemoveStaleTemporaries(const std::string& path);

// The --checkpoint DIR of commands made of minimisations (compress): one DIR/min-<key>.jpk per
// finished minimisation (a state file: positions and box bit for bit; meta.minimization: key,
// version and git of the build, the exact summary). A file that is missing, unreadable,
// truncated or of another build is a miss (the minimisation is redone and the file rewritten).
class DirectoryMinimizationCache : public MinimizationCache {
 public:
  explicit DirectoryMinimizationCache(std::string dir) : dir_(std::move(dir)) {}
  bool Lookup(std::uint64_t key, Packing& packing, MinimizerSummary& summary) override;
  void Store(std::uint64_t key, const Packing& packing, const MinimizerSummary& summary) override;
  std::size_t hits() const { return hits_; }
  std::size_t stores() const { return stores_; }
  // Entries in the directory now (min-*.jpk files).
  std::size_t Entries() const;
  // The provenance of the run: a fresh run records Provenance() in DIR/provenance.json; a
  // resumed one returns the interrupted run's from there (so its output is the same bytes).
  nlohmann::json RunProvenance(bool resume) const;
  // The run completed: remove the entries and provenance.json, and the directory if it is then
  // empty.
  void Remove() const;

 private:
  std::string Path(std::uint64_t key) const;
  std::string dir_;
  std::size_t hits_ = 0, stores_ = 0;
};

// Removes `path` and the temporaries a killed atomic write of it left beside it (PATH.tmp.*);
// errors are ignored (a checkpoint that is already gone).
void RemoveWithTemporaries(const std::string& path);

// --checkpoint DIR as every command takes it: --resume needs one, and DIR is a directory the
// command may create or fill that is not the output -o. False when no DIR was given.
bool CheckCheckpointDirectory(const std::string& dir, bool resume, const std::string& output);
// --checkpoint FILE (a snapshot that is removed when the run completes): a writable .jpk file
// (the native format keeps every bit, which a bit-exact --resume needs) that is not -o.
void CheckCheckpointFile(const std::string& path, const std::string& output);
// Error unless the checkpoint (file or directory) and the output -o are different paths.
void CheckCheckpointIsNotOutput(const std::string& checkpoint, const std::string& output);
// Creates DIR (Error naming the reason).
void CreateCheckpointDirectory(const std::string& dir);

// Passes progress on to `next` and writes every Reporter::OnCheckpoint snapshot atomically to
// `path` (native format, every bit kept) after `annotate` has added the command's own header keys
// (what its --resume checks and keeps). An empty path writes nothing.
class CheckpointFileWriter : public Reporter {
 public:
  CheckpointFileWriter(Reporter* next, std::string path, std::function<void(nlohmann::json& meta)> annotate)
      : next_(next), path_(std::move(path)), annotate_(std::move(annotate)) {}
  bool OnProgress(const Progress& p) override { return next_ ? next_->OnProgress(p) : true; }
  void OnCheckpoint(const State& snapshot) override;

 private:
  Reporter* next_;
  std::string path_;
  std::function<void(nlohmann::json& meta)> annotate_;
};

// --checkpoint DIR / --resume of such a command, checked up front: DIR must be a directory (or
// creatable); without --resume it must hold no entries (an earlier run's are kept, not mixed in
// silently); with --resume it must exist. Creates DIR.
void PrepareMinimizationCheckpoint(const std::string& dir, bool resume, const std::string& output);

// The vibrational density of states as CSV (omega_lo_rad_s, omega_hi_rad_s, dos_s_per_rad), written
// atomically; `comment` lines (without '#') first. Shared by `moduli --dos` and `report --dos`.
void WriteDosTable(const std::string& path, const jampack::VibrationalSpectrum& v,
                   const std::vector<std::string>& comment = {});

}  // namespace jampack::app
