// jampack: one binary, subcommands. Thin: parse options, call the library, log, write files.
#include "commands.h"
#include "common.h"
#include "jampack/core/error.h"
#include "jampack/version.h"

#include <filesystem>
#include <iostream>
#include <new>
#include <string>

namespace jampack::app {
void AddStageCommands(CLI::App& app) {
  AddGenerateCommand(app);
  AddConvertCommand(app);
  AddInfoCommand(app);
  AddCompressCommand(app);
  AddSweepCommand(app);
  AddModuliCommand(app);
  AddAnalyzeCommand(app);
  AddReportCommand(app);
  AddImportCommand(app);
  AddDemCommand(app);
}
}  // namespace jampack::app

int main(int argc, char** argv) {
  jampack::app::SetCommandLine(argc, argv);
  CLI::App app{"jampack: jammed packings of compressible spheres, and their measurement"};
  app.set_version_flag("--version", std::string(jampack::kVersion) + " (" + jampack::kGitDescribe + ")");
  app.add_flag("-q,--quiet", jampack::app::Flags().quiet, "No log lines on stderr");
  app.require_subcommand(1);
  app.fallthrough();  // global flags (e.g. --quiet) may follow the subcommand
  jampack::app::AddStageCommands(app);
  jampack::app::AddRunCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "jampack: error: " << e.what() << '\n';
    return 2;
  } catch (const jampack::Error& e) {
    std::cerr << "jampack: error: " << e.what() << '\n';
    return 1;
  } catch (const std::bad_alloc&) {
    // A user error (N or a file too large for this machine) more often than a bug.
    std::cerr << "jampack: error: out of memory: the input or the requested N needs more memory than this "
                 "machine has (try a smaller --n or input)\n";
    return 1;
  } catch (const std::filesystem::filesystem_error& e) {
    // e.g. creating an output directory inside a read-only folder or over a file.
    std::string where = e.path1().string();
    if (!e.path2().empty()) where += " -> " + e.path2().string();
    std::cerr << "jampack: error: " << (where.empty() ? "" : where + ": ") << e.code().message() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "jampack: internal error: " << e.what() << '\n';
    return 3;
  }
  return 0;
}
