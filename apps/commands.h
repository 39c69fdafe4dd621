#pragma once
// Subcommand registration. Each apps/cmd_<name>.cpp defines one Add<Name>Command, which adds its
// subcommand to the CLI and sets the callback that runs it. Callbacks throw jampack::Error (or
// CLI11 errors) on bad input; main() prints one line and exits non-zero.
#include <CLI/CLI.hpp>

namespace jampack::app {
void AddGenerateCommand(CLI::App& app);
void AddConvertCommand(CLI::App& app);
void AddInfoCommand(CLI::App& app);
void AddCompressCommand(CLI::App& app);
void AddSweepCommand(CLI::App& app);
void AddModuliCommand(CLI::App& app);
void AddAnalyzeCommand(CLI::App& app);
void AddReportCommand(CLI::App& app);
void AddImportCommand(CLI::App& app);
void AddDemCommand(CLI::App& app);
void AddRunCommand(CLI::App& app);
// Every subcommand except `run` (main.cpp; `run` executes its stages through them).
void AddStageCommands(CLI::App& app);
}  // namespace jampack::app
