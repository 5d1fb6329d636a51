#include <myocem/base/input_error.h>
#include <myocem/cell/reference_integrator.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <string>

namespace myocem::cell
{
  struct ReferenceIntegrator::Impl
  {
    const CellModel    &model;
    SUNContext          context = nullptr;
    N_Vector            y       = nullptr;
    SUNMatrix           matrix  = nullptr;
    SUNLinearSolver     solver  = nullptr;
    void               *cvode   = nullptr;
    std::vector<double> inputs;
    bool                needs_restart = true;

    explicit Impl(const CellModel &m)
      : model(m)
    {}

    static int rhs(realtype t, N_Vector y, N_Vector ydot, void *data)
    {
      auto *self = static_cast<Impl *>(data);
      self->model.kernels().rhs(1, t, N_VGetArrayPointer(y), 1, self->model.parameters().data(),
                                self->inputs.data(), N_VGetArrayPointer(ydot));
      return 0;
    }

    ~Impl()
    {
      if (cvode)
        CVodeFree(&cvode);
      if (solver)
        SUNLinSolFree(solver);
      if (matrix)
        SUNMatDestroy(matrix);
      if (y)
        N_VDestroy(y);
      if (context)
        SUNContext_Free(&context);
    }
  };

  namespace
  {
    void check(const int flag, const char *what)
    {
      if (flag < 0)
        throw RunError(std::string("CVODE: ") + what + " failed with flag " + std::to_string(flag) +
                       " (" + CVodeGetReturnFlagName(flag) + ")");
    }
  } // namespace

  ReferenceIntegrator::ReferenceIntegrator(const CellModel &model, const double rtol, const double atol)
    : impl(std::make_unique<Impl>(model))
    , y(model.initial_state())
  {
    const unsigned n = model.n_states();
    check(SUNContext_Create(nullptr, &impl->context), "SUNContext_Create");
    impl->y      = N_VNew_Serial(n, impl->context);
    impl->matrix = SUNDenseMatrix(n, n, impl->context);
    impl->solver = SUNLinSol_Dense(impl->y, impl->matrix, impl->context);
    impl->cvode  = CVodeCreate(CV_BDF, impl->context);
    for (unsigned k = 0; k < n; ++k)
      NV_Ith_S(impl->y, k) = y[k];
    check(CVodeInit(impl->cvode, &Impl::rhs, 0.0, impl->y), "CVodeInit");
    check(CVodeSetUserData(impl->cvode, impl.get()), "CVodeSetUserData");
    check(CVodeSStolerances(impl->cvode, rtol, atol), "CVodeSStolerances");
    check(CVodeSetLinearSolver(impl->cvode, impl->solver, impl->matrix), "CVodeSetLinearSolver");
    check(CVodeSetMaxNumSteps(impl->cvode, 1000000), "CVodeSetMaxNumSteps");
    impl->inputs.assign(model.n_inputs(), 0.0);
  }

  ReferenceIntegrator::~ReferenceIntegrator() = default;

  void ReferenceIntegrator::reset(const std::vector<double> &state, const double time)
  {
    y                   = state;
    t                   = time;
    impl->needs_restart = true;
  }

  void ReferenceIntegrator::advance(const double t_end, const std::vector<double> &inputs)
  {
    if (t_end <= t)
      return;
    if (inputs != impl->inputs)
      {
        impl->inputs        = inputs;
        impl->needs_restart = true;
      }
    if (impl->needs_restart)
      {
        for (std::size_t k = 0; k < y.size(); ++k)
          NV_Ith_S(impl->y, k) = y[k];
        check(CVodeReInit(impl->cvode, t, impl->y), "CVodeReInit");
        impl->needs_restart = false;
      }
    check(CVodeSetStopTime(impl->cvode, t_end), "CVodeSetStopTime");
    realtype reached = t;
    check(CVode(impl->cvode, t_end, impl->y, &reached, CV_NORMAL), "CVode");
    t = reached;
    for (std::size_t k = 0; k < y.size(); ++k)
      y[k] = NV_Ith_S(impl->y, k);
  }

  long ReferenceIntegrator::n_steps() const
  {
    long steps = 0;
    CVodeGetNumSteps(impl->cvode, &steps);
    return steps;
  }
} // namespace myocem::cell
