#include <myocem/base/input_error.h>
#include <myocem/base/names.h>
#include <myocem/base/parameter_file.h>
#include <myocem/cell/cell_model.h>
#include <myocem/cell/state_file.h>
#include <myocem/io/summary_writer.h>

#include <deal.II/base/parameter_handler.h>

#include <map>

namespace myocem::cell
{
  namespace
  {
    std::map<std::string, const GeneratedModel *> &registry()
    {
      static std::map<std::string, const GeneratedModel *> models;
      return models;
    }
  } // namespace

  bool register_generated_model(const GeneratedModel &model)
  {
    registry()[model.name] = &model;
    return true;
  }

  std::vector<std::string> model_names()
  {
    return keys_of(registry());
  }

  std::string model_names_pattern()
  {
    return selection_pattern(model_names());
  }

  const GeneratedModel &find_model(const std::string &name)
  {
    const auto it = registry().find(name);
    if (it == registry().end())
      throw InputError("unknown cell model '" + name + "'; known: " + model_names_pattern());
    return *it->second;
  }

  CellModel::CellModel(const std::string &name)
    : model(&find_model(name))
    , parameter_values(model->parameter_defaults, model->parameter_defaults + model->n_parameters)
  {}

  void CellModel::declare_parameters(dealii::ParameterHandler &prm, const std::string &default_model)
  {
    prm.enter_subsection("Cell model");
    prm.declare_entry("Model", default_model, dealii::Patterns::Selection(model_names_pattern()),
                      "The cell model at every point: a model generated from CellML (see "
                      "doc/cell_models.md; `myocem --list-studies` and models/*.roles).");
    declare_initial_state_entry(prm, "Initial state file", "`Model`");
    // Every model's overridable parameters, each in the model's subsection, so
    // that the .prm file can set those of the model it selects.
    for (const auto &[name, gm] : registry())
      {
        prm.enter_subsection(name);
        for (unsigned k = 0; k < gm->n_parameters; ++k)
          prm.declare_entry(gm->parameter_names[k],
                            io::json_number(gm->parameter_defaults[k]),
                            dealii::Patterns::Double(),
                            std::string("Model constant in ") + gm->parameter_units[k] +
                              " (CellML default).");
        prm.leave_subsection();
      }
    prm.leave_subsection();
  }

  void CellModel::parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file)
  {
    prm.enter_subsection("Cell model");
    model = &find_model(prm.get("Model"));
    prm.leave_subsection();
    read_parameters(prm);
    read_initial_state(prm, file, "Initial state file");
  }

  void CellModel::declare_initial_state_entry(dealii::ParameterHandler &prm, const std::string &entry,
                                              const std::string &model_entry)
  {
    prm.declare_entry(entry, "", dealii::Patterns::FileName(),
                      "A state file written by an earlier run (its final_state.txt: one `name = value` "
                      "per line, every state of " + model_entry + "), relative to this file: the state "
                      "its cells start from, and that of the active stress calibration. Empty: the CellML "
                      "file's initial values.");
  }

  void CellModel::read_initial_state(dealii::ParameterHandler &prm, const ParameterFile &file,
                                     const std::string &entry)
  {
    prm.enter_subsection("Cell model");
    const std::string name = prm.get(entry);
    prm.leave_subsection();
    initial_values.clear();
    if (name.empty())
      return;
    const std::string path     = "Cell model/" + entry;
    const std::string resolved = file.resolve_path(name);
    file.require_readable(path, resolved);
    try
      {
        initial_values = read_state_file(resolved, *this);
      }
    catch (const InputError &e)
      {
        throw InputError(file.where(path) + "entry '" + path + "': " + e.what());
      }
  }

  void CellModel::set_initial_state(std::vector<double> y)
  {
    if (!y.empty() && y.size() != model->n_states)
      throw InputError("cell model '" + std::string(model->name) + "' has " + std::to_string(model->n_states) +
                       " states; an initial state of " + std::to_string(y.size()) + " values was given");
    initial_values = std::move(y);
  }

  void CellModel::read_parameters(dealii::ParameterHandler &prm)
  {
    prm.enter_subsection("Cell model");
    parameter_values.assign(model->n_parameters, 0.0);
    prm.enter_subsection(model->name);
    for (unsigned k = 0; k < model->n_parameters; ++k)
      parameter_values[k] = prm.get_double(model->parameter_names[k]);
    prm.leave_subsection();
    prm.leave_subsection();
  }

  std::vector<double> CellModel::initial_state() const
  {
    if (!initial_values.empty())
      return initial_values;
    return std::vector<double>(model->initial_state, model->initial_state + model->n_states);
  }

  bool CellModel::has_state_role(const std::string &role) const
  {
    for (unsigned r = 0; r < model->n_state_roles; ++r)
      if (role == model->state_roles[r].role)
        return true;
    return false;
  }

  unsigned CellModel::state_index(const std::string &role) const
  {
    for (unsigned r = 0; r < model->n_state_roles; ++r)
      if (role == model->state_roles[r].role)
        return model->state_roles[r].index;
    throw InputError("cell model '" + std::string(model->name) + "' has no state with role '" +
                     role + "' in its role map");
  }

  namespace
  {
    unsigned index_in(const char *const *names, const unsigned n, const std::string &name,
                      const std::string &what, const char *model)
    {
      for (unsigned k = 0; k < n; ++k)
        if (name == names[k])
          return k;
      throw InputError("cell model '" + std::string(model) + "' has no " + what + " '" + name + "'");
    }
  } // namespace

  unsigned CellModel::parameter_index(const std::string &name) const
  {
    return index_in(model->parameter_names, model->n_parameters, name, "parameter", model->name);
  }

  void CellModel::set_parameter(const std::string &name, const double value)
  {
    parameter_values[parameter_index(name)] = value;
  }

  double CellModel::parameter(const std::string &name) const
  {
    return parameter_values[parameter_index(name)];
  }

  unsigned CellModel::input_index(const std::string &label) const
  {
    return index_in(model->input_names, model->n_inputs, label, "input", model->name);
  }

  unsigned CellModel::output_index(const std::string &label) const
  {
    return index_in(model->output_names, model->n_outputs, label, "output", model->name);
  }

  unsigned CellModel::state_index_by_name(const std::string &name) const
  {
    for (unsigned k = 0; k < model->n_states; ++k)
      if (name == model->state_names[k])
        return k;
    throw InputError("cell model '" + std::string(model->name) + "' has no state '" + name + "'");
  }
} // namespace myocem::cell
