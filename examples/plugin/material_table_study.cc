// A user's study: the homogeneous uniaxial nominal stress of the selected
// material (subsection Material) at a list of stretches, as a table and a
// summary; `set Study type = material table`.
#include <myocem/io/summary_writer.h>
#include <myocem/io/timeseries_writer.h>
#include <myocem/mechanics/material.h>
#include <myocem/studies/study.h>

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <memory>
#include <vector>

namespace example
{
  class MaterialTableStudy : public myocem::Study
  {
  public:
    static void declare_parameters(dealii::ParameterHandler &prm)
    {
      myocem::mechanics::declare_material_parameters(prm);
      prm.enter_subsection("Material table");
      prm.declare_entry("Stretches", "0.8, 1.0, 1.2", dealii::Patterns::List(dealii::Patterns::Double(0)),
                        "Fiber stretches of the table.");
      prm.leave_subsection();
    }

    void parse_parameters(dealii::ParameterHandler &prm, const myocem::ParameterFile &) override
    {
      material = myocem::mechanics::create_material(prm);
      prm.enter_subsection("Material table");
      stretches.clear();
      for (const auto &s : dealii::Utilities::split_string_list(prm.get("Stretches")))
        stretches.push_back(std::stod(s));
      prm.leave_subsection();
    }

    void run(const myocem::RunContext &context) override
    {
      if (!context.is_root())
        return;
      std::vector<double>           stress;
      myocem::io::TimeseriesWriter csv(context.output->file("table.csv"), {"stretch", "nominal_stress_N_per_cm2"});
      for (const double l : stretches)
        {
          stress.push_back(0.1 * material->uniaxial_nominal_stress(l)); // kPa -> N/cm^2
          csv.add_row({l, stress.back()});
        }
      csv.close();
      context.summary->add("stretch", stretches);
      context.summary->add("nominal_stress_N_per_cm2", stress);
    }

  private:
    std::unique_ptr<myocem::mechanics::Material> material;
    std::vector<double>                          stretches;
  };

  MYOCEM_REGISTER_STUDY(MaterialTableStudy, "material table",
                        "An example plugin: the uniaxial nominal stress of the selected material at given stretches.")
} // namespace example
