#ifndef MYOCEM_CELL_CELL_MODEL_H
#define MYOCEM_CELL_CELL_MODEL_H

#include <myocem/cell/generated_model.h>

#include <string>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace myocem
{
  class ParameterFile;
}

namespace myocem::cell
{
  /**
   * A cell model chosen in the .prm file: the generated kernels, the
   * values of its overridable parameters and the state its cells start
   * from. Parameters are read from
   *
   *   subsection Cell model
   *     set Model = shorten_2007_fast
   *     set Initial state file = rested.txt
   *     subsection shorten_2007_fast
   *       set razumova/T_tot = 140
   *
   * where every model's parameters are declared (one subsection entry per
   * parameter, named component/variable as in the CellML file). The
   * initial state is the CellML file's unless a state file (an earlier
   * run's final_state.txt) gives another: every solver that starts cells
   * (single cell, fibers, half-sarcomere, muscle, the active stress
   * calibration) takes initial_state().
   */
  class CellModel
  {
  public:
    /// The model registered as @p name, with default parameters.
    explicit CellModel(const std::string &name);

    /// Declares `subsection Cell model`; @p default_model is the default of `Model`.
    static void declare_parameters(dealii::ParameterHandler &prm,
                                   const std::string        &default_model = "shorten_2007_fast");
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file);
    /// This model's constants from subsection `Cell model/<its name>` (what
    /// parse_parameters() does for the model that `Cell model/Model` names;
    /// the muscle's type I fibers take theirs from there too).
    void read_parameters(dealii::ParameterHandler &prm);

    const GeneratedModel &kernels() const { return *model; }
    const std::string     name() const { return model->name; }
    unsigned              n_states() const { return model->n_states; }
    unsigned              n_inputs() const { return model->n_inputs; }
    unsigned              n_outputs() const { return model->n_outputs; }
    const std::vector<double> &parameters() const { return parameter_values; }
    /// The state the cells start from: the CellML file's initial values,
    /// or those read by read_initial_state() or set by set_initial_state().
    std::vector<double>        initial_state() const;
    /// Starts the cells from @p y (n_states() values) instead of the CellML
    /// file's values; an empty @p y returns to those.
    void set_initial_state(std::vector<double> y);
    /// The state file that entry `Cell model/<entry>` names, relative to the
    /// .prm file (empty: the CellML file's values). Throws InputError naming
    /// the .prm file, line and entry, and the state file's line, if it
    /// cannot be read or does not give every state of this model.
    void read_initial_state(dealii::ParameterHandler &prm, const ParameterFile &file, const std::string &entry);
    /// Declares @p entry, a state file of the model that @p model_entry
    /// names, in the current subsection (`Cell model`).
    static void declare_initial_state_entry(dealii::ParameterHandler &prm, const std::string &entry,
                                            const std::string &model_entry);

    /// Index of the state with role @p role (Vm, A2, ...); throws if none.
    unsigned state_index(const std::string &role) const;
    bool     has_state_role(const std::string &role) const;
    /// Index of the state called component/variable; throws if none.
    unsigned state_index_by_name(const std::string &name) const;

    /// Index of the parameter called component/variable; throws if none.
    unsigned parameter_index(const std::string &name) const;
    void     set_parameter(const std::string &name, double value);
    double   parameter(const std::string &name) const;
    /// Index of the input (e.g. "sarcomere length") or output (e.g.
    /// "gamma") with that label; throws InputError naming the model if none.
    unsigned input_index(const std::string &label) const;
    unsigned output_index(const std::string &label) const;

    double membrane_capacitance() const
    {
      return parameter_values[model->membrane_capacitance_parameter];
    }

  private:
    const GeneratedModel *model;
    std::vector<double>   parameter_values;
    std::vector<double>   initial_values; ///< empty: the model's own
  };

  /// Names of all registered models, sorted.
  std::vector<std::string> model_names();
  std::string              model_names_pattern();
  const GeneratedModel    &find_model(const std::string &name);
} // namespace myocem::cell

#endif
