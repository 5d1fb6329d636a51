#ifndef MYOCEM_MECHANICS_MATERIAL_H
#define MYOCEM_MECHANICS_MATERIAL_H

#include <deal.II/base/tensor.h>
#include <deal.II/differentiation/ad.h>

#include <functional>
#include <map>
#include <memory>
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

namespace myocem::mechanics
{
  /// The number type of the automatically differentiated residual: forward
  /// mode with the 9 components of F as the independent variables, stored
  /// in the number itself (Sacado's SFad), so that no operation allocates
  /// (the dynamic DFad took a heap block per number; doc/performance.md).
  using ADNumber = Sacado::Fad::SFad<double, 9>;
} // namespace myocem::mechanics

namespace dealii
{
  // deal.II's tensors know Sacado's DFad as a scalar; the same for SFad.
  template <>
  struct EnableIfScalar<myocem::mechanics::ADNumber>
  {
    using type = myocem::mechanics::ADNumber;
  };
  namespace internal
  {
    template <>
    struct ProductTypeImpl<myocem::mechanics::ADNumber, myocem::mechanics::ADNumber>
    {
      using type = myocem::mechanics::ADNumber;
    };
    template <>
    struct ProductTypeImpl<myocem::mechanics::ADNumber, double>
    {
      using type = myocem::mechanics::ADNumber;
    };
    template <>
    struct ProductTypeImpl<double, myocem::mechanics::ADNumber>
    {
      using type = myocem::mechanics::ADNumber;
    };
  } // namespace internal
} // namespace dealii

namespace myocem::mechanics
{
  /// The value of a number with or without derivatives: for materials
  /// written once for double and ADNumber.
  inline double value_of(const double x) { return x; }
  inline double value_of(const ADNumber &x) { return x.val(); }

  /**
   * A hyperelastic material of the muscle tissue: the second Piola–Kirchhoff
   * stress without the hydrostatic part, S(C) (the solver adds −p J C⁻¹), as
   * a function of the right Cauchy–Green tensor C, the referential fiber
   * direction a0 and the normalized active stress gamma. Stresses in kPa.
   * Differentiated automatically (Sacado) for the consistent tangent;
   * gamma is a differentiated number too, since the coupled model lets it
   * depend on the fiber stretch within a step (the cross-bridges' stiffness).
   */
  class Material
  {
  public:
    virtual ~Material() = default;
    virtual dealii::Tensor<2, 3, ADNumber> stress(const dealii::Tensor<2, 3, ADNumber> &C,
                                                  const dealii::Tensor<1, 3>           &a0,
                                                  const ADNumber                       &gamma) const = 0;
    /// The same stress in plain numbers, for residuals without a tangent.
    /// The default evaluates stress() with undifferentiated numbers; a
    /// material may override it with a cheaper plain-number version.
    virtual dealii::Tensor<2, 3> stress_value(const dealii::Tensor<2, 3> &C, const dealii::Tensor<1, 3> &a0,
                                              double gamma) const;
    /// The pressure (kPa) at which S - p C^-1 vanishes at F = I.
    virtual double reference_pressure() const = 0;
    /// Shear modulus mu (kPa) at F = I, for scaling the pressure block.
    virtual double shear_modulus() const = 0;

    /// Nominal stress (kPa) of the homogeneous uniaxial stretch lambda along
    /// a0 = x with stress-free lateral faces, passive: from stress() at
    /// C = diag(lambda^2, 1/lambda, 1/lambda) (valid for materials
    /// transversely isotropic about x), P11 = lambda S11 - p / lambda with
    /// p = S22 / lambda. Materials may override it with a closed form.
    virtual double uniaxial_nominal_stress(double lambda) const;
  };

  /**
   * The registry of materials (ASPECT-style plugins): `subsection Material`,
   * `set Model = NAME`, and the model's parameters in its own subsection
   * `subsection NAME`. A material class provides
   *
   *   static void declare_parameters(dealii::ParameterHandler &prm);
   *   void parse_parameters(dealii::ParameterHandler &prm);
   *
   * (both inside its subsection) and registers itself in its source file
   * with MYOCEM_REGISTER_MATERIAL(class, "name", "description"); a shared
   * library loaded by `set Additional shared libraries` can add materials.
   */
  struct MaterialInfo
  {
    std::string                                                      name, description;
    std::function<void(dealii::ParameterHandler &)>                  declare_parameters;
    std::function<std::unique_ptr<Material>(dealii::ParameterHandler &)> create;
  };
  bool                      register_material(const MaterialInfo &info);
  std::vector<std::string>  material_names();
  /// Declares subsection Material with `Model` and every material's subsection.
  void                      declare_material_parameters(dealii::ParameterHandler &prm);
  /// The material selected in subsection Material, with its parameters.
  std::unique_ptr<Material> create_material(dealii::ParameterHandler &prm);
  /// The material @p name with the parameters of its subsection of "Material".
  std::unique_ptr<Material> create_material(dealii::ParameterHandler &prm, const std::string &name);

  /// Materials of the physical volumes (material ids) listed in
  /// `Material/Models by volume` ("1: transversely isotropic muscle, 2:
  /// tendon"); volumes not listed take `Material/Model`. InputError naming
  /// the entry of @p file for an unknown material or a malformed list.
  std::map<unsigned, std::shared_ptr<const Material>> create_volume_materials(dealii::ParameterHandler &prm,
                                                                              const ParameterFile      &file);

  /**
   * Heidlauf & Roehrle (2014), eqs. 1–2: S = S_iso + S_ani + S_act with
   *   S_iso = 2 c10 I + 2 c01 (I1 I − C)           (Mooney–Rivlin),
   *   S_ani = b1 (λf^(d1−2) − λf^−2) a0 ⊗ a0       (fibers),
   *   S_act = λf^−1 Pmax γ a0 ⊗ a0                 (active),
   * λf = sqrt(a0 · C a0). Table 2: c10 = 6.352e-10 kPa, c01 = 3.627 kPa,
   * b1 = 2.756e-5 kPa, d1 = 43.373, Pmax = 73 kPa (= 7.3 N/cm²). The
   * reference pressure is p0 = 2 c10 + 4 c01.
   */
  class TransverselyIsotropicMuscle : public Material
  {
  public:
    static void declare_parameters(dealii::ParameterHandler &prm);
    void        parse_parameters(dealii::ParameterHandler &prm);

    dealii::Tensor<2, 3, ADNumber> stress(const dealii::Tensor<2, 3, ADNumber> &C,
                                          const dealii::Tensor<1, 3> &a0, const ADNumber &gamma) const override;
    dealii::Tensor<2, 3>           stress_value(const dealii::Tensor<2, 3> &C, const dealii::Tensor<1, 3> &a0,
                                                double gamma) const override;
    double                         reference_pressure() const override { return 2 * c10 + 4 * c01; }
    double                         shear_modulus() const override { return 2 * (c10 + c01); }

    /// The nominal stress (kPa) of the homogeneous uniaxial stretch lambda
    /// along the fibers with free lateral faces, passive: the closed form
    /// P11 = 2 c10 (λ − λ⁻²) + 2 c01 (1 − λ⁻³) + b1 (λ^(d1−1) − λ⁻¹).
    double uniaxial_nominal_stress(double lambda) const override;

    double c10 = 6.352e-10, c01 = 3.627, b1 = 2.756e-5, d1 = 43.373, p_max = 73.0; // kPa

  private:
    /// S(C) for either number type: one formula for the tangent and the
    /// plain residual.
    template <typename Number>
    dealii::Tensor<2, 3, Number> stress_of(const dealii::Tensor<2, 3, Number> &C, const dealii::Tensor<1, 3> &a0,
                                           const Number &gamma) const;
  };
} // namespace myocem::mechanics

/// Registers material class @p classname under @p name (a string literal).
#define MYOCEM_REGISTER_MATERIAL(classname, name, description)                                      \
  namespace                                                                                         \
  {                                                                                                 \
    const bool myocem_material_registered_##classname = ::myocem::mechanics::register_material(     \
      {name, description, &classname::declare_parameters,                                           \
       [](dealii::ParameterHandler &prm) -> std::unique_ptr<::myocem::mechanics::Material> {        \
         auto material = std::make_unique<classname>();                                             \
         material->parse_parameters(prm);                                                           \
         return material;                                                                           \
       }});                                                                                         \
  }

#endif
