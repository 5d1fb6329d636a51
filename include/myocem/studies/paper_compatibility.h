#ifndef MYOCEM_STUDIES_PAPER_COMPATIBILITY_H
#define MYOCEM_STUDIES_PAPER_COMPATIBILITY_H

// Switches of subsection `Paper compatibility` that more than one study has:
// choices of the paper's own implementation (OpenCMISS-Iron and the group's
// CellML files), off by default. doc/paper_comparison.md gives the evidence
// for each one and what it does to the paper's numbers.

#include <initializer_list>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  class ParameterFile;
  namespace cell
  {
    class CellModel;
  }
} // namespace myocem

namespace myocem::studies::paper_compatibility
{
  /// Declares `Cooperativity bracket` in the subsection that @p prm is in.
  void declare_cooperativity_bracket(dealii::ParameterHandler &prm);

  /// Reads `Cooperativity bracket` (in the subsection that @p prm is in,
  /// Paper compatibility) and, if it is `squared`, sets the parameter
  /// heidlauf_xb/cooperativity_exponent of every one of @p models to 2, so
  /// that every fiber type of the study has eq. 7's bracket squared. A model
  /// without that parameter is refused, naming the entry.
  void apply_cooperativity_bracket(const dealii::ParameterHandler &prm, const ParameterFile &file,
                                   std::initializer_list<cell::CellModel *> models);

  /// Refuses, naming the entry `Cell model/<model>/heidlauf_xb/
  /// cooperativity_exponent`, an exponent of eq. 7 other than 1 or 2 in any
  /// of @p models (a model without that parameter passes): other values
  /// give a model the paper does not have, and B(fs_max, 0) would be
  /// calibrated for it silently.
  void check_cooperativity_exponent(const ParameterFile &file, std::initializer_list<const cell::CellModel *> models);
} // namespace myocem::studies::paper_compatibility

#endif
