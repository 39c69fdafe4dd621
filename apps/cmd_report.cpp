// jampack report: the command line of apps/report.h.
#include "commands.h"
#include "report.h"

#include <memory>

namespace jampack::app {

void AddReportCommand(CLI::App& app) {
  auto a = std::make_shared<ReportArgs>();
  CLI::App* c = app.add_subcommand(
      "report", "The seed paper's figures (stress and coordination vs phi, P(f), participation number, force chains) "
                "and a one-page report from a sweep directory");
  c->add_option("input", a->input, "Sweep directory (jampack sweep -o DIR): one packing or an ensemble of seed-*/")->required();
  c->add_option("-o,--output", a->output, "Output directory (default report)");
  c->add_option("--python", a->python, "Python interpreter with matplotlib (default /usr/bin/python3)");
  c->add_flag("--dos", a->dos,
              "Also the vibrational density of states of every state (dense, N' <= 2000; ~6 s each at N = 1000): "
              "figure 4, D(omega) and omega* against Z' - 6");
  c->add_option("--density", a->density, "Grain density for --dos [kg/m^3] (default 2500)");
  c->add_option("--script", a->script, "Figure script (default $JAMPACK_SCRIPTS/report.py, else the installed PREFIX/share/jampack/report.py, else scripts/report.py of the source tree)");
  a->analysis.AddTo(c);
  c->callback([a] { RunReport(*a); });
}

}  // namespace jampack::app
