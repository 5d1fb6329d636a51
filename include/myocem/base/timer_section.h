#ifndef MYOCEM_BASE_TIMER_SECTION_H
#define MYOCEM_BASE_TIMER_SECTION_H

#include <deal.II/base/timer.h>

#include <memory>

namespace myocem
{
  /// A TimerOutput section for the enclosing scope if there is a timer
  /// (the solvers and studies run with or without one).
  inline std::unique_ptr<dealii::TimerOutput::Scope> timer_section(dealii::TimerOutput *timer, const char *section)
  {
    return timer ? std::make_unique<dealii::TimerOutput::Scope>(*timer, section) : nullptr;
  }
} // namespace myocem

#endif
