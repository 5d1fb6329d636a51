#ifndef MYOCEM_STUDIES_PASSIVE_STRETCH_STUDY_H
#define MYOCEM_STUDIES_PASSIVE_STRETCH_STUDY_H

#include <myocem/mechanics/material.h>
#include <myocem/mechanics/quasi_static_solver.h>
#include <myocem/studies/study.h>

#include <memory>
#include <vector>

namespace myocem::studies
{
  /**
   * The passive muscle specimen stretched along its fibers
   * (`set Study type = passive stretch`): the 3D mixed u–p solver with the
   * boundary conditions of the paper's experiments, whose exact solution is
   * the homogeneous uniaxial stretch. Writes the nominal stress (reaction
   * force over the initial cross-section) per stretch, the closed form and
   * their relative difference, Newton iterations and max |J − 1|.
   */
  class PassiveStretchStudy : public Study
  {
  public:
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm, const ParameterFile &file) override;
    void        run(const RunContext &context) override;

  private:
    std::unique_ptr<mechanics::Material>  material;
    mechanics::QuasiStaticSolver::Parameters geometry;
    std::vector<double>                     stretches;
    double                                  max_increment = 0.05;
    unsigned                                max_step_halvings = 3;
    std::vector<unsigned>                   refinements{0};
  };
} // namespace myocem::studies

#endif
