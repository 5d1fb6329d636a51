#ifndef MYOCEM_CELL_STATE_FILE_H
#define MYOCEM_CELL_STATE_FILE_H

#include <myocem/cell/cell_model.h>

#include <string>
#include <vector>

namespace myocem::cell
{
  /// Writes one cell's state as `component/variable = value` lines (full
  /// precision), headed by the model name.
  void write_state_file(const std::string &path, const CellModel &model, const std::vector<double> &y,
                        double time_ms);

  /// Reads a state file for @p model; every state must be given exactly
  /// once. Errors name the file and line.
  std::vector<double> read_state_file(const std::string &path, const CellModel &model);
} // namespace myocem::cell

#endif
