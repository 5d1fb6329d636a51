#include <myocem/base/input_error.h>
#include <myocem/fibers/section_seeds.h>

#include <deal.II/base/mpi.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <vector>

using myocem::fibers::place_section_seeds;
using myocem::fibers::SectionSeeds;

namespace
{
  using Lattice = std::vector<std::array<long long, 2>>;

  /// An ellipse with a notch cut into it (not convex), in the order (i, j).
  Lattice notched_ellipse()
  {
    Lattice out;
    for (long long i = -60; i <= 60; ++i)
      for (long long j = -35; j <= 35; ++j)
        if ((i / 60.0) * (i / 60.0) + (j / 35.0) * (j / 35.0) <= 1 && !(i > 20 && std::llabs(j) < 5))
          out.push_back({{i, j}});
    return out;
  }

  struct Reference
  {
    std::vector<std::array<double, 2>> seeds;
    double                             covering_radius = 0, area_variation = 0;
  };

  /// The seeding of SectionSeeds by its definition, on one process: every
  /// sample compared with every seed, the Z-order by bits interleaved one by
  /// one, the centroids and the spread from sums in doubles.
  Reference reference_seeds(const Lattice &lattice, const std::size_t N, const unsigned iterations)
  {
    const std::size_t                  M = lattice.size();
    std::vector<std::array<double, 2>> x(M);
    for (std::size_t k = 0; k < M; ++k)
      x[k] = {{double(lattice[k][0]), double(lattice[k][1])}};
    const auto z = [&](const std::size_t k) {
      unsigned long long key = 0;
      for (unsigned b = 0; b < 21; ++b)
        {
          if (((lattice[k][0] + (1LL << 20)) >> b) & 1)
            key += 1ULL << (2 * b);
          if (((lattice[k][1] + (1LL << 20)) >> b) & 1)
            key += 1ULL << (2 * b + 1);
        }
      return key;
    };
    std::vector<std::size_t> curve(M);
    for (std::size_t k = 0; k < M; ++k)
      curve[k] = k;
    std::sort(curve.begin(), curve.end(), [&](auto a, auto b) { return z(a) < z(b); });
    Reference r;
    for (std::size_t s = 0; s < N; ++s)
      r.seeds.push_back(x[curve[std::min(M - 1, std::size_t((s + 0.5) * M / N))]]);
    std::vector<std::size_t> owner(M);
    const auto               assign = [&]() {
      double radius = 0;
      for (std::size_t k = 0; k < M; ++k)
        {
          double best = 1e300;
          for (std::size_t s = 0; s < N; ++s)
            {
              const double d = std::hypot(x[k][0] - r.seeds[s][0], x[k][1] - r.seeds[s][1]);
              if (d < best)
                best = d, owner[k] = s;
            }
          radius = std::max(radius, best);
        }
      return radius;
    };
    for (unsigned it = 0; it < iterations; ++it)
      {
        assign();
        std::vector<std::array<double, 3>> sum(N, {{0, 0, 0}});
        for (std::size_t k = 0; k < M; ++k)
          sum[owner[k]] = {{sum[owner[k]][0] + x[k][0], sum[owner[k]][1] + x[k][1], sum[owner[k]][2] + 1}};
        for (std::size_t s = 0; s < N; ++s)
          if (sum[s][2] > 0)
            r.seeds[s] = {{sum[s][0] / sum[s][2], sum[s][1] / sum[s][2]}};
      }
    assign();
    std::vector<double>                nearest(N, 1e300);
    std::vector<std::array<double, 2>> snapped = r.seeds;
    for (std::size_t k = 0; k < M; ++k)
      {
        const double d = std::hypot(x[k][0] - r.seeds[owner[k]][0], x[k][1] - r.seeds[owner[k]][1]);
        if (d < nearest[owner[k]])
          nearest[owner[k]] = d, snapped[owner[k]] = x[k];
      }
    r.seeds           = snapped;
    r.covering_radius = assign();
    std::vector<double> count(N, 0.0);
    for (std::size_t k = 0; k < M; ++k)
      count[owner[k]] += 1;
    double mean = 0, var = 0;
    for (const double c : count)
      mean += c / N;
    for (const double c : count)
      var += (c - mean) * (c - mean) / N;
    r.area_variation = std::sqrt(var) / mean;
    return r;
  }

  /// Runs the seeding with the samples dealt out by @p rank_of and checks
  /// this rank's block against the reference.
  SectionSeeds check_against_reference(const Lattice                                                           &all,
                                       const std::function<unsigned(std::size_t, const std::array<long long, 2> &)> &rank_of,
                                       const std::size_t N, const unsigned iterations, const Reference &reference)
  {
    const unsigned rank = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD);
    Lattice        mine;
    for (std::size_t k = 0; k < all.size(); ++k)
      if (rank_of(k, all[k]) == rank)
        mine.push_back(all[k]);
    const SectionSeeds placed = place_section_seeds(mine, N, iterations, MPI_COMM_WORLD);
    EXPECT_EQ(placed.samples, all.size());
    EXPECT_EQ(placed.n_seeds, N);
    const unsigned P = dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD);
    EXPECT_EQ(placed.first_seed, N * rank / P);
    EXPECT_EQ(placed.seeds.size(), N * (rank + 1) / P - N * rank / P);
    for (std::size_t s = 0; s < placed.seeds.size(); ++s)
      {
        EXPECT_EQ(placed.seeds[s][0], reference.seeds[placed.first_seed + s][0]) << placed.first_seed + s;
        EXPECT_EQ(placed.seeds[s][1], reference.seeds[placed.first_seed + s][1]) << placed.first_seed + s;
      }
    EXPECT_EQ(placed.samples_here, all.size() * (rank + 1) / P - all.size() * rank / P); // its range of the curve
    EXPECT_EQ(placed.covering_radius, reference.covering_radius);
    EXPECT_NEAR(placed.area_variation, reference.area_variation, 1e-12);
    EXPECT_DOUBLE_EQ(placed.mean_spacing, std::sqrt(double(all.size()) / N));
    return placed;
  }
} // namespace

TEST(SectionSeeds, SeedsOverTheRanksAreThoseOfTheirDefinition)
{
  // 6 000 samples of a notched ellipse, 400 seeds, 20 Lloyd iterations,
  // the samples dealt out over the ranks in stripes across the section (as
  // cells would), cyclically (every rank's samples spread over the whole
  // section) and all on the last rank: the same seeds, bit for bit, as the
  // definition computed on one process, and the same covering radius.
  const Lattice     all = notched_ellipse();
  const std::size_t N   = 400;
  const unsigned    P   = dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD);
  const Reference   reference = reference_seeds(all, N, 20);
  std::printf("%zu samples, %zu seeds: covering radius %.3f, area variation %.4f (lattice spacings)\n", all.size(), N,
              reference.covering_radius, reference.area_variation);

  const auto stripes = [&](std::size_t, const std::array<long long, 2> &x) { return unsigned((x[0] + 60) * P / 121); };
  const std::vector<SectionSeeds> placed{
    check_against_reference(all, stripes, N, 20, reference),
    check_against_reference(
      all, [&](std::size_t k, const std::array<long long, 2> &) { return unsigned(k % P); }, N, 20, reference),
    check_against_reference(
      all, [&](std::size_t, const std::array<long long, 2> &) { return P - 1; }, N, 20, reference)};

  // However the samples came, each rank works on its range of the Z-order
  // curve (M / P samples, checked above) and receives the seeds near it,
  // not those of the whole section.
  for (const auto &p : placed)
    {
      const std::size_t received = dealii::Utilities::MPI::max(p.max_seeds_received, MPI_COMM_WORLD);
      if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
        std::printf("%u ranks: at most %zu of %zu seeds received by a rank at once\n", P, received, N);
      if (P >= 3)
        {
          EXPECT_LT(received, 0.8 * N);
        }
    }
}

TEST(SectionSeeds, ALongThinSectionWidensTheMargin)
{
  // A row of 800 samples and 2 seeds, at 200 and 600 spacings along: the
  // first margin is 2 mean spacings + 2 = 42, and on 3 ranks the middle
  // range of the curve, [267, 533), lies farther than that from both seeds,
  // so that the ranks must widen it before they agree with the definition
  // (with the margin's check taken out, that rank has no seed at all).
  Lattice all;
  for (long long i = 0; i < 800; ++i)
    all.push_back({{i, 0}});
  const unsigned  P         = dealii::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD);
  const Reference reference = reference_seeds(all, 2, 10);
  EXPECT_EQ(reference.seeds[0][0], 200);
  EXPECT_EQ(reference.seeds[1][0], 600);
  check_against_reference(
    all, [&](std::size_t k, const std::array<long long, 2> &) { return unsigned(k * P / all.size()); }, 2, 10,
    reference);
}

TEST(SectionSeeds, TooFewSamplesAreRefusedOnEveryRank)
{
  // 4 samples per seed at least; fewer: RunError on every rank, not a hang.
  Lattice mine;
  if (dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0)
    for (long long i = 0; i < 10; ++i)
      mine.push_back({{i, 0}});
  EXPECT_THROW(place_section_seeds(mine, 3, 5, MPI_COMM_WORLD), myocem::RunError);
  EXPECT_NO_THROW(place_section_seeds(mine, 2, 5, MPI_COMM_WORLD));
}
