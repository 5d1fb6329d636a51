#ifndef MYOCEM_FIBERS_SECTION_SEEDS_H
#define MYOCEM_FIBERS_SECTION_SEEDS_H

#include <mpi.h>

#include <array>
#include <cstddef>
#include <vector>

namespace myocem::fibers
{
  /**
   * Seeds that cover a sampled cross-section evenly, placed by the ranks
   * together: each rank brings the lattice points (i, j) of the section in
   * its own cells (every point on exactly one rank), and no rank holds the
   * samples or the seeds of the whole section.
   *
   *  1. Start: the samples in the order of a Z-order (Morton) curve through
   *     the lattice; seed s starts at the sample of position
   *     ⌊(s + 1/2) M / N⌋ of M. The order is found over the ranks: each
   *     rank's range of the curve is cut by a bisection of the keys, so that
   *     rank r receives the samples of positions [M r / P, M (r + 1) / P),
   *     and works on those from then on: M / P samples in a compact region
   *     (at most 16 boxes), however the ranks' cells held them.
   *  2. Lloyd iterations: every sample goes to its nearest seed (the lowest
   *     seed number of equally near ones), every seed to the centroid of its
   *     samples. A rank receives the seeds within a margin of its range's
   *     boxes, and the margin grows until every sample's nearest seed
   *     is nearer than the margin, so that no seed farther off could be
   *     nearer. The centroid sums are integers, summed on the seed's rank:
   *     no order of the ranks or the samples changes them.
   *  3. Each seed moves onto its nearest sample among its own (the first in
   *     the order (i, j) of equally near ones).
   *
   * Seed s is kept by the rank of its block [N r / P, N (r + 1) / P). The
   * seeds are the same bits on any rank count and any distribution of the
   * samples over the ranks.
   */
  struct SectionSeeds
  {
    std::size_t                         n_seeds    = 0;
    std::size_t                         first_seed = 0; ///< of this rank's block
    std::vector<std::array<double, 2>>  seeds;          ///< this rank's block, in lattice units (i, j)
    std::size_t                         samples         = 0; ///< of all ranks
    std::size_t                         samples_here    = 0; ///< this rank's range of the curve, M / P of them
    double                              mean_spacing    = 0; ///< sqrt(samples / n_seeds), lattice units
    double                              covering_radius = 0; ///< largest distance of a sample to its seed, lattice units
    double                              area_variation  = 0; ///< coefficient of variation of the seeds' sample counts
    std::size_t                         max_seeds_received = 0; ///< most seeds this rank received at once (those near its samples)
  };

  /// Collective over @p comm: @p n_seeds seeds of the samples of all ranks,
  /// after @p lloyd_iterations iterations (see SectionSeeds). RunError on
  /// every rank if the ranks hold fewer than 4 samples per seed.
  SectionSeeds place_section_seeds(const std::vector<std::array<long long, 2>> &samples, std::size_t n_seeds,
                                   unsigned lloyd_iterations, MPI_Comm comm);
} // namespace myocem::fibers

#endif
