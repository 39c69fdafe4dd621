// jampack run RUN.toml: a pipeline described in a file, as stages with their options, run in
// order through the same subcommands (and so the same checks and library calls) as the
// equivalent command lines. docs/run-files.md has the format; in short:
//
//   [[stage]]
//   command = "generate"        # any subcommand except run
//   n = 1000                    # --n 1000: each key is the flag without "--" ("_" or "-")
//   seed = 3
//   pressure = 1e5
//   output = "p.jpk"            # -o / --output
//
//   [[stage]]
//   command = "compress"
//   input = "p.jpk"             # the positional argument
//   friction = 0.3
//   sigma_zz = [1e5, 1e6]       # arrays: comma-separated values
//   json = true                 # flags: true gives --json, false leaves it out
//   output = "ramp"
//
// Every stage is checked before the first one runs (the command exists, every key is one of its
// options, the values have a usable type, CLI11's own checks of the options pass; an input
// file exists or is the output of an earlier stage), so a typo in the last stage costs nothing.
// Each output records the run in its provenance (`provenance.run`: the file, its text, the
// stage), beside the equivalent command line.
#include "commands.h"
#include "common.h"
#include "jampack/core/error.h"

#include <toml++/toml.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace jampack::app {
namespace {

namespace fs = std::filesystem;

struct Stage {
  std::string command;
  std::vector<std::string> args;  // after "jampack COMMAND"
  std::vector<std::string> inputs, outputs;  // files it reads (positional input, --from) and writes
  int line = 0;
};

std::string Where(const std::string& file, const toml::node& n) {
  return file + ":" + std::to_string(n.source().begin.line);
}

// A TOML scalar as the text CLI11 parses: integers as written, floats in the fewest of 15-17
// digits that give the same double back, strings verbatim.
bool ScalarText(const toml::node& v, std::string* out) {
  char buf[40];
  if (auto s = v.as_string()) {
    *out = s->get();
  } else if (auto i = v.as_integer()) {
    *out = std::to_string(i->get());
  } else if (auto f = v.as_floating_point()) {
    for (int digits = 15; digits <= 17; ++digits) {  // the shortest text that gives the same double
      std::snprintf(buf, sizeof buf, "%.*g", digits, f->get());
      if (std::strtod(buf, nullptr) == f->get()) break;
    }
    *out = buf;
  } else {
    return false;
  }
  return true;
}

// The subcommand `name` of a fresh CLI with every stage command, or nullptr.
CLI::App* StageCommand(CLI::App& app, const std::string& name) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    if (sub->get_name() == name) return sub;
  return nullptr;
}

std::vector<Stage> ReadRunFile(const std::string& path, std::string* text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the run file");
  std::ostringstream ss;
  ss << in.rdbuf();
  *text = ss.str();
  toml::table root;
  try {
    root = toml::parse(*text, path);
  } catch (const toml::parse_error& e) {
    throw Error(path + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
  }
  for (auto&& [key, node] : root)
    if (key.str() != "stage")
      throw Error(Where(path, node) + ": unknown top-level key '" + std::string(key.str()) +
                  "' (a run file is a list of [[stage]] tables)");
  const toml::array* stages = root["stage"].as_array();
  if (!stages || stages->empty()) throw Error(path + ": no [[stage]] tables");
  std::vector<Stage> out;
  for (std::size_t k = 0; k < stages->size(); ++k) {
    const toml::node& sn = *stages->get(k);
    const toml::table* t = sn.as_table();
    if (!t) throw Error(Where(path, sn) + ": stage " + std::to_string(k + 1) + " is not a table");
    const std::string at = Where(path, sn) + ": stage " + std::to_string(k + 1);
    const toml::node* cmd = t->get("command");
    if (!cmd || !cmd->is_string()) throw Error(at + ": needs command = \"NAME\" (e.g. generate, compress)");
    Stage st;
    st.command = cmd->as_string()->get();
    st.line = sn.source().begin.line;
    CLI::App app;
    AddStageCommands(app);
    CLI::App* sub = StageCommand(app, st.command);
    if (!sub)
      throw Error(Where(path, *cmd) + ": stage " + std::to_string(k + 1) + ": unknown command '" + st.command +
                  "' (generate, compress, sweep, moduli, analyze, report, dem, convert, info, import-lammps)");
    for (auto&& [key_, v] : *t) {
      std::string key(key_.str());
      if (key == "command") continue;
      const std::string where = Where(path, v) + ": stage " + std::to_string(k + 1) + " (" + st.command + ")";
      for (char& c : key)
        if (c == '_') c = '-';
      const CLI::Option* opt = nullptr;
      std::string flag;
      if (key == "input" && sub->get_option_no_throw("input")) {
        opt = sub->get_option_no_throw("input");
      } else if (key == "output") {
        opt = sub->get_option_no_throw("--output");
        flag = "-o";
      } else {
        opt = sub->get_option_no_throw("--" + key);
        flag = "--" + key;
      }
      if (!opt) throw Error(where + ": '" + std::string(key_.str()) + "' is not an option of `jampack " + st.command + "`");
      std::vector<std::string> values;
      if (const toml::array* arr = v.as_array()) {
        std::string joined;
        for (std::size_t e = 0; e < arr->size(); ++e) {
          std::string s;
          if (!ScalarText(*arr->get(e), &s))
            throw Error(where + ": '" + std::string(key_.str()) + "': array elements must be numbers or strings");
          joined += (e ? "," : "") + s;
        }
        values.push_back(joined);
      } else if (auto b = v.as_boolean()) {
        if (opt->get_expected_min() != 0)
          throw Error(where + ": '" + std::string(key_.str()) + "' takes a value, not true/false");
        if (b->get()) st.args.push_back(flag);
        continue;
      } else {
        std::string s;
        if (!ScalarText(v, &s))
          throw Error(where + ": '" + std::string(key_.str()) + "' must be a number, a string, a boolean or an array");
        if (opt->get_expected_min() == 0)
          throw Error(where + ": '" + std::string(key_.str()) + "' is a flag: give true or false");
        values.push_back(s);
      }
      if (flag.empty()) {  // the positional input
        st.args.push_back(values.front());
        st.inputs.push_back(values.front());
      } else {
        st.args.push_back(flag);
        st.args.push_back(values.front());
        if (key == "from") st.inputs.push_back(values.front());
        if (flag == "-o") st.outputs.push_back(values.front());
      }
    }
    out.push_back(std::move(st));
  }
  return out;
}

// CLI11's checks of a stage's options (types, ranges it knows, excludes, required), without
// running it: its callback is replaced by nothing.
void CheckStage(const std::string& path, std::size_t k, const Stage& st) {
  CLI::App app;
  app.require_subcommand(1);
  AddStageCommands(app);
  StageCommand(app, st.command)->callback([] {});
  std::vector<std::string> argv_s = {"jampack", st.command};
  argv_s.insert(argv_s.end(), st.args.begin(), st.args.end());
  std::vector<char*> argv;
  for (std::string& s : argv_s) argv.push_back(s.data());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    throw Error(path + ":" + std::to_string(st.line) + ": stage " + std::to_string(k + 1) + " (" + st.command +
                "): " + e.what());
  }
}

void RunRun(const std::string& path) {
  std::string text;
  const std::vector<Stage> stages = ReadRunFile(path, &text);
  std::vector<std::string> produced;
  for (std::size_t k = 0; k < stages.size(); ++k) {
    CheckStage(path, k, stages[k]);
    for (const std::string& in : stages[k].inputs) {
      bool earlier = false;
      const fs::path p = fs::path(in).lexically_normal();
      for (const std::string& o : produced) {  // the output itself, or a file in an output directory
        const fs::path rel = p.lexically_relative(fs::path(o).lexically_normal());
        earlier = earlier || (!rel.empty() && *rel.begin() != "..");
      }
      if (!earlier && !fs::exists(in))
        throw Error(path + ":" + std::to_string(stages[k].line) + ": stage " + std::to_string(k + 1) + " (" +
                    stages[k].command + "): input " + in + " does not exist and no earlier stage writes it (or its directory)");
    }
    produced.insert(produced.end(), stages[k].outputs.begin(), stages[k].outputs.end());
  }
  for (std::size_t k = 0; k < stages.size(); ++k) {
    const Stage& st = stages[k];
    std::vector<std::string> argv_s = {"jampack", st.command};
    argv_s.insert(argv_s.end(), st.args.begin(), st.args.end());
    SetCommandLine(argv_s);
    SetRunStage({{"file", path}, {"stage", k + 1}, {"stages", stages.size()}, {"text", text}});
    Log("run: stage " + std::to_string(k + 1) + "/" + std::to_string(stages.size()) + ": " + CommandLine());
    CLI::App app;
    app.require_subcommand(1);
    AddStageCommands(app);
    std::vector<char*> argv;
    for (std::string& s : argv_s) argv.push_back(s.data());
    try {
      app.parse(static_cast<int>(argv.size()), argv.data());
    } catch (const CLI::ParseError& e) {
      throw Error(path + ": stage " + std::to_string(k + 1) + " (" + st.command + "): " + e.what());
    } catch (const Error& e) {
      throw Error(path + ": stage " + std::to_string(k + 1) + " (" + st.command + "): " + e.what());
    }
  }
  Log("run: " + std::to_string(stages.size()) + " stages done");
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  CLI::App* c = app.add_subcommand("run", "Run a pipeline described in a TOML file: [[stage]] tables with command = "
                                          "\"NAME\" and that command's options (docs/run-files.md)");
  c->add_option("file", *path, "Run file (.toml)")->required();
  c->callback([path] { RunRun(*path); });
}

}  // namespace jampack::app
