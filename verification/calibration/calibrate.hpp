#pragma once
// `rtlm calibrate`: fits the models' cost tables to the published targets
// (verification/calibration/targets.json) with Ceres on surrogates built from full `rtlm run`s,
// re-checks by full runs at the fitted point, writes the fitted parameter file and a report
// (docs/calibration.md, scripts/calibrate).
#include <CLI/CLI.hpp>

namespace rtlm::calibration {

// Registers the subcommand on `app`; run_subcommand() runs it after parsing.
CLI::App* add_subcommand(CLI::App& app);
int run_subcommand();

}  // namespace rtlm::calibration
