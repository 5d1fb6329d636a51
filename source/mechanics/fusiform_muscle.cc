#include <myocem/base/input_error.h>
#include <myocem/mechanics/fusiform_muscle.h>

#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/manifold_lib.h>
#include <deal.II/grid/tria.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

namespace myocem::mechanics
{
  using namespace dealii;

  double FusiformMuscle::radius(const double x) const
  {
    const double s = x - tendon_length - 0.5 * belly_length;
    if (std::fabs(s) >= 0.5 * belly_length)
      return tendon_radius;
    const double c = std::cos(M_PI * s / belly_length);
    return tendon_radius + (belly_radius - tendon_radius) * c * c;
  }

  unsigned FusiformMuscle::tendon_cells() const
  {
    const unsigned n = cells_along;
    const double   T = tendon_length, L = belly_length;
    return T > 0 ? std::clamp(unsigned(std::lround(n * T / (L + 2 * T))), 1u, (n - 1) / 2) : 0;
  }

  double FusiformMuscle::tendon_interface() const { return -1 + 2.0 * tendon_cells() / cells_along; }

  // Along x: the first and last tendon_cells() of the cylinder's cells take
  // the tendons, the others the belly; each part is stretched linearly.
  Point<3> FusiformMuscle::from_cylinder(const Point<3> &p) const
  {
    const double   T = tendon_length, L = belly_length;
    const unsigned k_t   = tendon_cells();
    const double   t_end = tendon_interface();
    const double   t     = p[0];
    double         x;
    if (k_t == 0)
      x = (t + 1) / 2 * L;
    else if (t < t_end)
      x = (t + 1) / (t_end + 1) * T;
    else if (t > -t_end)
      x = T + L + (t + t_end) / (1 + t_end) * T;
    else
      x = T + (t - t_end) / (-2 * t_end) * L;
    const double r = radius(x), y = r * p[1], z = r * p[2];
    if (!(bend_radius > 0))
      return Point<3>(x, y, z);
    const double Rb = bend_radius, x_mid = T + 0.5 * L, a = (x - x_mid) / Rb;
    return Point<3>(x_mid + (Rb + y) * std::sin(a), (Rb + y) * std::cos(a) - Rb, z);
  }

  Point<3> FusiformMuscle::to_cylinder(const Point<3> &X) const
  {
    const double T = tendon_length, L = belly_length;
    double       x = X[0], y = X[1];
    if (bend_radius > 0)
      {
        // Rb + y > 0 (the bend radius exceeds the belly radius), so the
        // angle and the distance from the bend's centre give x and y back.
        const double Rb = bend_radius, x_mid = T + 0.5 * L;
        const double a  = std::atan2(X[0] - x_mid, X[1] + Rb);
        x               = x_mid + Rb * a;
        y               = std::hypot(X[0] - x_mid, X[1] + Rb) - Rb;
      }
    const unsigned k_t   = tendon_cells();
    const double   t_end = tendon_interface();
    double         t;
    if (k_t == 0)
      t = 2 * x / L - 1;
    else if (x < T)
      t = x / T * (t_end + 1) - 1;
    else if (x > T + L)
      t = (x - T - L) / T * (1 + t_end) - t_end;
    else
      t = t_end + (x - T) / L * (-2 * t_end);
    const double r = radius(x);
    return Point<3>(t, y / r, X[2] / r);
  }

  namespace
  {
    /// A manifold of the cylinder seen through the spindle map: a new point
    /// is found among the surrounding points pulled back to the cylinder,
    /// by the cylinder's own manifold, and pushed forward again.
    class SpindleManifold : public Manifold<3>
    {
    public:
      SpindleManifold(std::shared_ptr<const Triangulation<3>> cylinder, const types::manifold_id id,
                      const FusiformMuscle &shape)
        : cylinder(std::move(cylinder))
        , id(id)
        , shape(shape)
      {}

      std::unique_ptr<Manifold<3>> clone() const override
      {
        return std::make_unique<SpindleManifold>(cylinder, id, shape);
      }

      Point<3> get_new_point(const ArrayView<const Point<3>> &surrounding,
                             const ArrayView<const double>   &weights) const override
      {
        std::vector<Point<3>> pulled(surrounding.size());
        for (std::size_t i = 0; i < surrounding.size(); ++i)
          pulled[i] = shape.to_cylinder(surrounding[i]);
        return shape.from_cylinder(cylinder->get_manifold(id).get_new_point(make_array_view(pulled), weights));
      }

    private:
      std::shared_ptr<const Triangulation<3>> cylinder; ///< owns the manifolds it is refined with
      types::manifold_id                      id;
      FusiformMuscle                          shape;
    };

    constexpr types::manifold_id hull_manifold = 0, interior_manifold = 1;
  } // namespace

  void make_fusiform_muscle(const FusiformMuscle &shape, Triangulation<3, 3> &mesh)
  {
    if (!(shape.belly_length > 0) || !(shape.tendon_length >= 0) || !(shape.belly_radius > 0) ||
        !(shape.tendon_radius > 0) || shape.cells_along < (shape.tendon_length > 0 ? 3u : 1u))
      throw InputError("a fusiform muscle needs lengths and radii > 0 and at least three cells along "
                       "(one per tendon, one for the belly)");
    // deal.II's cylinder along x in [-1, 1], radius 1 (surfaces 1 left,
    // 2 right, 0 hull), with the manifolds it is refined with, kept for the
    // refinement below.
    auto curved = std::make_shared<Triangulation<3>>();
    GridGenerator::subdivided_cylinder(*curved, shape.cells_along, 1.0, 1.0);
    // The coarse spindle starts as a flat copy of it.
    Triangulation<3> coarse;
    coarse.copy_triangulation(*curved);
    curved->set_all_manifold_ids(interior_manifold);
    curved->set_all_manifold_ids_on_boundary(0, hull_manifold);
    curved->set_manifold(hull_manifold, CylindricalManifold<3>(0));
    TransfiniteInterpolationManifold<3> interior;
    interior.initialize(*curved);
    curved->set_manifold(interior_manifold, interior);

    // The coarse spindle: the flat copy of the cylinder, tagged and mapped.
    const double t_end = shape.tendon_interface();
    // Material ids from the cells' centres before the mapping.
    for (const auto &cell : coarse.active_cell_iterators())
      cell->set_material_id(std::fabs(cell->center()[0]) > -t_end + 1e-12 && shape.tendon_cells() > 0
                              ? FusiformMuscle::tendon_volume
                              : FusiformMuscle::muscle_volume);
    // Surfaces: cylinder ids 1 (left), 2 (right), 0 (hull) become 0, 1, 2.
    for (const auto &cell : coarse.active_cell_iterators())
      for (const auto f : cell->face_indices())
        if (cell->face(f)->at_boundary())
          {
            const auto id = cell->face(f)->boundary_id();
            cell->face(f)->set_boundary_id(id == 1 ? FusiformMuscle::origin
                                                   : id == 2 ? FusiformMuscle::insertion : FusiformMuscle::free_surface);
          }
    coarse.set_all_manifold_ids(numbers::flat_manifold_id);
    coarse.reset_all_manifolds();
    GridTools::transform([&](const Point<3> &p) { return shape.from_cylinder(p); }, coarse);
    GridGenerator::flatten_triangulation(coarse, mesh);

    // Every cell, face and line takes the manifold of its twin in the
    // cylinder (the same coarse cells in the same order, checked by their
    // vertices), then the whole is refined on the curved surface and made
    // flat again.
    auto twin = curved->begin(0);
    for (auto cell = mesh.begin(0); cell != mesh.end(0); ++cell, ++twin)
      {
        for (const auto v : cell->vertex_indices())
          if (shape.to_cylinder(cell->vertex(v)).distance(twin->vertex(v)) > 1e-10)
            throw std::logic_error("make_fusiform_muscle: the coarse spindle's cells are not the cylinder's");
        cell->set_manifold_id(twin->manifold_id());
        for (const auto f : cell->face_indices())
          cell->face(f)->set_manifold_id(twin->face(f)->manifold_id());
        for (const auto l : cell->line_indices())
          cell->line(l)->set_manifold_id(twin->line(l)->manifold_id());
      }
    mesh.set_manifold(hull_manifold, SpindleManifold(curved, hull_manifold, shape));
    mesh.set_manifold(interior_manifold, SpindleManifold(curved, interior_manifold, shape));
    mesh.refine_global(shape.refinements);
    for (const auto &cell : mesh.cell_iterators()) // the parents too, not only the active cells
      cell->set_all_manifold_ids(numbers::flat_manifold_id);
    mesh.reset_all_manifolds();
  }
} // namespace myocem::mechanics
