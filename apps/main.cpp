// jampack: one binary, subcommands. Thin: parse options, call the library, log, write files.
#include "commands.h"
#include "common.h"
#include "jampack/core/error.h"
#include "jampack/version.h"

#include <iostream>

int main(int argc, char** argv) {
  jampack::app::SetCommandLine(argc, argv);
  CLI::App app{"jampack: jammed packings of compressible spheres, and their measurement"};
  app.set_version_flag("--version", std::string(jampack::kVersion) + " (" + jampack::kGitDescribe + ")");
  app.add_flag("-q,--quiet", jampack::app::Flags().quiet, "No log lines on stderr");
  app.require_subcommand(1);
  app.fallthrough();  // global flags (e.g. --quiet) may follow the subcommand
  jampack::app::AddGenerateCommand(app);
  jampack::app::AddConvertCommand(app);
  jampack::app::AddInfoCommand(app);
  jampack::app::AddCompressCommand(app);
  jampack::app::AddSweepCommand(app);
  jampack::app::AddModuliCommand(app);
  jampack::app::AddAnalyzeCommand(app);
  jampack::app::AddReportCommand(app);
  jampack::app::AddImportCommand(app);
  jampack::app::AddDemCommand(app);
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
  } catch (const std::exception& e) {
    std::cerr << "jampack: internal error: " << e.what() << '\n';
    return 3;
  }
  return 0;
}
