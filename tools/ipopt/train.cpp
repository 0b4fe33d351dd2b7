// The training run of tools/build-ipopt's profile-guided build: solves many small problems of
// the shape of a HOLM primitive (sparse collocation with phase durations as variables, a
// friction-cone wrench at a contact on an outline, inequalities, a nonconvex exact Hessian)
// through the code paths the project uses (re-solves of one application, IPOPT's Pardiso
// interface opening the project's KKT library, the benchmark's options, warm starts and the
// limited-memory Hessian), so that the compiler learns which branches and calls of IPOPT are
// hot. Its results are not used; it prints how many solves converged.
//
// Usage: train KKT_LIBRARY
//
// The problem: an ellipse pushed in the plane by one contact through a vertex friction cone,
// with a partner spring and damper pulling toward the goal, over two phases of `kIntervals`
// intervals. Per knot: pose (x, z, phi), velocity, contact angle beta, cone coefficients a1,
// a2 >= 0 and the wrench (fx, fz, tau) as variables; trapezoidal collocation per interval and
// component; the wrench from the cone at every knot; the world contact point in a box; total
// time bounded. Derivatives come from second-order dual numbers over each local function.

#include "IpIpoptApplication.hpp"
#include "IpTNLP.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

using namespace Ipopt;

namespace {

constexpr int kDim = 7;  // the most arguments of a local function

// A value with its gradient and Hessian over kDim seed directions.
struct Dual {
  double v = 0.0;
  std::array<double, kDim> g{};
  std::array<double, kDim * kDim> h{};
};

Dual constant(double c) {
  Dual d;
  d.v = c;
  return d;
}

Dual operator+(const Dual& a, const Dual& b) {
  Dual r;
  r.v = a.v + b.v;
  for (int i = 0; i < kDim; ++i) r.g[i] = a.g[i] + b.g[i];
  for (int i = 0; i < kDim * kDim; ++i) r.h[i] = a.h[i] + b.h[i];
  return r;
}

Dual operator*(double c, const Dual& a) {
  Dual r;
  r.v = c * a.v;
  for (int i = 0; i < kDim; ++i) r.g[i] = c * a.g[i];
  for (int i = 0; i < kDim * kDim; ++i) r.h[i] = c * a.h[i];
  return r;
}

Dual operator-(const Dual& a, const Dual& b) { return a + (-1.0) * b; }

Dual operator*(const Dual& a, const Dual& b) {
  Dual r;
  r.v = a.v * b.v;
  for (int i = 0; i < kDim; ++i) r.g[i] = a.g[i] * b.v + a.v * b.g[i];
  for (int i = 0; i < kDim; ++i)
    for (int j = 0; j < kDim; ++j)
      r.h[i * kDim + j] = a.h[i * kDim + j] * b.v + a.v * b.h[i * kDim + j] + a.g[i] * b.g[j] +
                          a.g[j] * b.g[i];
  return r;
}

// f(a) with f' = d1 and f'' = d2 at a.v.
Dual chain(const Dual& a, double f, double d1, double d2) {
  Dual r;
  r.v = f;
  for (int i = 0; i < kDim; ++i) r.g[i] = d1 * a.g[i];
  for (int i = 0; i < kDim; ++i)
    for (int j = 0; j < kDim; ++j)
      r.h[i * kDim + j] = d1 * a.h[i * kDim + j] + d2 * a.g[i] * a.g[j];
  return r;
}

Dual sin(const Dual& a) { return chain(a, std::sin(a.v), std::cos(a.v), -std::sin(a.v)); }
Dual cos(const Dual& a) { return chain(a, std::cos(a.v), -std::sin(a.v), -std::cos(a.v)); }

// The task's parameters.
struct Task {
  double goal[3];
  double mass, inertia, stiffness, damping, mu, semi_a, semi_b;
};

constexpr int kIntervals = 6;                   // per phase
constexpr int kKnots = 2 * kIntervals + 1;      // knots 0..=2n
constexpr int kPerKnot = 12;                    // q(3) v(3) beta a1 a2 w(3)
constexpr int kVars = kKnots * kPerKnot + 2;    // and the two durations
constexpr int kQ = 0, kV = 3, kBeta = 6, kA = 7, kW = 9;

int var(int knot, int offset) { return knot * kPerKnot + offset; }
int duration(int phase) { return kKnots * kPerKnot + phase; }

// The local functions: the constraint families, then the cost terms (as in HOLM's cost: the goal
// distance, the path increments of pose and contact angle, the wrench changes, the forces).
enum Kind { kCollocation, kWrench, kWorkspace, kTotalTime, kGoal, kPath, kSmoothness, kForce };

// One local function: its arguments (global variable indices), its rows and what it is.
struct Element {
  std::vector<int> args;
  int first_row;  // -1 for a cost term
  int rows;
  Kind kind;
  int component;  // of the state, for the collocation
  std::vector<int> jacobian;  // entry of (row r, argument a) at r * args + a
  std::vector<int> hessian;   // entry of (argument a, argument b) at a * args + b, a >= b
};

using Pattern = std::map<std::pair<int, int>, int>;

// The structure call of the Jacobian or Hessian callback: each entry's row and column.
void write_pattern(const Pattern& entries, Index* rows, Index* cols) {
  for (const auto& entry : entries) {
    rows[entry.second] = entry.first.first;
    cols[entry.second] = entry.first.second;
  }
}

class Push : public TNLP {
 public:
  Task task{};
  std::vector<double> start_x;  // a warm start, if not empty
  int solves = 0, converged = 0;

  Push() {
    int row = 0;
    for (int i = 0; i + 1 < kKnots; ++i) {
      const int phase = i < kIntervals ? 0 : 1;
      for (int c = 0; c < 3; ++c) {
        add({var(i, kQ + c), var(i + 1, kQ + c), var(i, kV + c), var(i + 1, kV + c),
             duration(phase), var(i, kW + c), var(i + 1, kW + c)},
            row, 2, kCollocation, c);
        row += 2;
      }
    }
    for (int k = 0; k < kKnots; ++k) {
      add({var(k, kQ + 2), var(k, kBeta), var(k, kA), var(k, kA + 1), var(k, kW),
           var(k, kW + 1), var(k, kW + 2)},
          row, 3, kWrench, 0);
      row += 3;
      add({var(k, kQ), var(k, kQ + 1), var(k, kQ + 2), var(k, kBeta)}, row, 2, kWorkspace, 0);
      row += 2;
    }
    add({duration(0), duration(1)}, row, 1, kTotalTime, 0);
    rows_ = row + 1;
    add({var(kKnots - 1, kQ), var(kKnots - 1, kQ + 1), var(kKnots - 1, kQ + 2)}, -1, 1, kGoal,
        0);
    for (int i = 0; i + 1 < kKnots; ++i) {
      for (int c = 0; c < 3; ++c) add({var(i, kQ + c), var(i + 1, kQ + c)}, -1, 1, kPath, 0);
      add({var(i, kBeta), var(i + 1, kBeta)}, -1, 1, kPath, 0);
      for (int c = 0; c < 3; ++c)
        add({var(i, kW + c), var(i + 1, kW + c)}, -1, 1, kSmoothness, 0);
    }
    for (int k = 0; k < kKnots; ++k) add({var(k, kA), var(k, kA + 1)}, -1, 1, kForce, 0);
    // Sparsity: dense blocks per element, merged.
    for (const Element& e : elements_) {
      if (e.first_row >= 0)
        for (int r = 0; r < e.rows; ++r)
          for (int a : e.args) jacobian_.emplace(std::make_pair(e.first_row + r, a), 0);
      for (int a : e.args)
        for (int b : e.args)
          if (a >= b) hessian_.emplace(std::make_pair(a, b), 0);
    }
    int k = 0;
    for (auto& entry : jacobian_) entry.second = k++;
    k = 0;
    for (auto& entry : hessian_) entry.second = k++;
    for (Element& e : elements_) {
      const size_t width = e.args.size();
      if (e.first_row >= 0)
        for (int r = 0; r < e.rows; ++r)
          for (int a : e.args) e.jacobian.push_back(jacobian_.at({e.first_row + r, a}));
      e.hessian.assign(width * width, -1);
      for (size_t a = 0; a < width; ++a)
        for (size_t b = 0; b < width; ++b)
          if (e.args[a] >= e.args[b]) e.hessian[a * width + b] = hessian_.at({e.args[a], e.args[b]});
    }
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = kVars;
    m = rows_;
    nnz_jac = static_cast<Index>(jacobian_.size());
    nnz_h = static_cast<Index>(hessian_.size());
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index, Number* xl, Number* xu, Index, Number* gl, Number* gu) override {
    for (int k = 0; k < kKnots; ++k) {
      for (int c = 0; c < 6; ++c) {
        double lo = -10.0, hi = 10.0;
        if (k == 0) lo = hi = 0.0;
        if (k == kKnots - 1) {
          const double centre = c < 3 ? task.goal[c] : 0.0;
          lo = centre - 0.01;
          hi = centre + 0.01;
        }
        xl[var(k, c)] = lo;
        xu[var(k, c)] = hi;
      }
      xl[var(k, kBeta)] = -4.0 * M_PI;
      xu[var(k, kBeta)] = 4.0 * M_PI;
      for (int j = 0; j < 2; ++j) {
        xl[var(k, kA + j)] = 0.0;
        xu[var(k, kA + j)] = 100.0;
      }
      for (int c = 0; c < 3; ++c) {
        xl[var(k, kW + c)] = -1e19;
        xu[var(k, kW + c)] = 1e19;
      }
    }
    for (int p = 0; p < 2; ++p) {
      xl[duration(p)] = 0.1;
      xu[duration(p)] = 3.5;
    }
    for (const Element& e : elements_) {
      if (e.first_row < 0) continue;
      for (int r = 0; r < e.rows; ++r) {
        double lo = 0.0, hi = 0.0;
        if (e.kind == kWorkspace) {
          lo = r == 0 ? -2.0 : -1.0;
          hi = r == 0 ? 3.0 : 1.0;
        } else if (e.kind == kTotalTime) {
          lo = -1e19;
          hi = 6.0;
        }
        gl[e.first_row + r] = lo;
        gu[e.first_row + r] = hi;
      }
    }
    return true;
  }

  bool get_starting_point(Index n, bool, Number* x, bool, Number*, Number*, Index, bool,
                          Number*) override {
    if (static_cast<Index>(start_x.size()) == n) {
      for (Index i = 0; i < n; ++i) x[i] = start_x[i];
      return true;
    }
    for (Index i = 0; i < n; ++i) x[i] = 0.0;
    for (int k = 0; k < kKnots; ++k) x[var(k, kBeta)] = M_PI;
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& f) override {
    f = 0.0;
    for (const Evaluated& e : at(x))
      if (e.element->first_row < 0) f += e.out[0].v;
    return true;
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad) override {
    for (Index i = 0; i < n; ++i) grad[i] = 0.0;
    for (const Evaluated& e : at(x)) {
      if (e.element->first_row >= 0) continue;
      for (size_t a = 0; a < e.element->args.size(); ++a)
        grad[e.element->args[a]] += e.out[0].g[a];
    }
    return true;
  }

  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    for (const Evaluated& e : at(x)) {
      if (e.element->first_row < 0) continue;
      for (int r = 0; r < e.element->rows; ++r) g[e.element->first_row + r] = e.out[r].v;
    }
    return true;
  }

  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* rows, Index* cols,
                  Number* values) override {
    if (values == nullptr) {
      write_pattern(jacobian_, rows, cols);
      return true;
    }
    std::fill(values, values + jacobian_.size(), 0.0);
    for (const Evaluated& e : at(x)) {
      const Element& el = *e.element;
      if (el.first_row < 0) continue;
      const size_t width = el.args.size();
      for (int r = 0; r < el.rows; ++r)
        for (size_t a = 0; a < width; ++a) values[el.jacobian[r * width + a]] += e.out[r].g[a];
    }
    return true;
  }

  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index, Index* rows, Index* cols, Number* values) override {
    if (values == nullptr) {
      write_pattern(hessian_, rows, cols);
      return true;
    }
    std::fill(values, values + hessian_.size(), 0.0);
    for (const Evaluated& e : at(x)) {
      const Element& el = *e.element;
      const size_t width = el.args.size();
      for (int r = 0; r < el.rows; ++r) {
        const double w = el.first_row < 0 ? obj_factor : lambda[el.first_row + r];
        for (size_t a = 0; a < width; ++a)
          for (size_t b = 0; b < width; ++b)
            if (el.args[a] >= el.args[b])
              values[el.hessian[a * width + b]] += w * e.out[r].h[a * kDim + b];
      }
    }
    return true;
  }

  bool intermediate_callback(AlgorithmMode, Index, Number, Number, Number, Number, Number,
                             Number, Number, Number, Index, const IpoptData*,
                             IpoptCalculatedQuantities*) override {
    return true;
  }

  void finalize_solution(SolverReturn status, Index n, const Number* x, const Number*,
                         const Number*, Index, const Number*, const Number*, Number,
                         const IpoptData*, IpoptCalculatedQuantities*) override {
    ++solves;
    if (status == SUCCESS) ++converged;
    solution.assign(x, x + n);
  }

  std::vector<double> solution;

 private:
  // One element's outputs at the cached point.
  struct Evaluated {
    const Element* element;
    std::vector<Dual> out;
  };

  std::vector<Element> elements_;
  Pattern jacobian_, hessian_;
  int rows_ = 0;
  std::vector<double> cached_x_;
  std::vector<Evaluated> cached_;

  // Every element evaluated at x, once per point.
  const std::vector<Evaluated>& at(const Number* x) {
    if (cached_x_.size() == static_cast<size_t>(kVars) &&
        std::equal(cached_x_.begin(), cached_x_.end(), x))
      return cached_;
    cached_x_.assign(x, x + kVars);
    cached_.clear();
    for (const Element& e : elements_) cached_.push_back({&e, evaluate(e, x)});
    return cached_;
  }

  void add(std::vector<int> args, int first_row, int rows, Kind kind, int component) {
    elements_.push_back({std::move(args), first_row, rows, kind, component, {}, {}});
  }

  std::vector<Dual> evaluate(const Element& e, const Number* x) const {
    std::array<Dual, kDim> z;
    for (size_t a = 0; a < e.args.size(); ++a) {
      z[a].v = x[e.args[a]];
      z[a].g[a] = 1.0;
    }
    const Task& t = task;
    switch (e.kind) {
      case kCollocation: {
        const Dual h = (1.0 / kIntervals) * z[4];
        const double inverse = e.component < 2 ? 1.0 / t.mass : 1.0 / t.inertia;
        const double goal = t.goal[e.component];
        auto acc = [&](const Dual& q, const Dual& v, const Dual& w) {
          return inverse * (w + t.stiffness * (constant(goal) - q) - t.damping * v);
        };
        const Dual position = z[1] - z[0] - 0.5 * (h * (z[2] + z[3]));
        const Dual velocity =
            z[3] - z[2] - 0.5 * (h * (acc(z[0], z[2], z[5]) + acc(z[1], z[3], z[6])));
        return {position, velocity};
      }
      case kWrench: {
        const Dual cb = cos(z[1]), sb = sin(z[1]);
        const Dual px = t.semi_a * cb, pz = t.semi_b * sb;
        const Dual nx = t.semi_b * cb, nz = t.semi_a * sb;    // outward normal
        const Dual tx = (-t.semi_a) * sb, tz = t.semi_b * cb;  // tangent, as long
        const Dual fx = (-1.0) * ((z[2] + z[3]) * nx) + t.mu * ((z[2] - z[3]) * tx);
        const Dual fz = (-1.0) * ((z[2] + z[3]) * nz) + t.mu * ((z[2] - z[3]) * tz);
        const Dual c = cos(z[0]), s = sin(z[0]);
        return {z[4] - (c * fx - s * fz), z[5] - (s * fx + c * fz), z[6] - (px * fz - pz * fx)};
      }
      case kWorkspace: {
        const Dual px = t.semi_a * cos(z[3]), pz = t.semi_b * sin(z[3]);
        const Dual c = cos(z[2]), s = sin(z[2]);
        return {z[0] + (c * px - s * pz), z[1] + (s * px + c * pz)};
      }
      case kTotalTime:
        return {z[0] + z[1]};
      case kGoal: {
        const Dual dx = z[0] - constant(t.goal[0]), dz = z[1] - constant(t.goal[1]);
        const Dual dphi = 0.3 * (z[2] - constant(t.goal[2]));
        return {100.0 * (dx * dx + dz * dz + dphi * dphi)};
      }
      case kPath:
      case kSmoothness: {
        const Dual d = z[1] - z[0];
        return {(e.kind == kPath ? 10.0 : 0.1) * (d * d)};
      }
      default:  // kForce
        return {1e-3 * (z[0] * z[0] + z[1] * z[1])};
    }
  }
};

// The benchmark's exact-Hessian options (crates/holm/src/benchmark.rs, `solver`) and the
// limited-memory ones, as the project's IPOPT driver sets them.
void set_options(OptionsList& o, const std::string& kkt, bool exact, bool strict) {
  o.SetStringValue("sb", "yes");
  o.SetIntegerValue("print_level", 0);
  o.SetNumericValue("tol", 1e-8);
  o.SetIntegerValue("max_iter", 3000);
  o.SetStringValue("hessian_approximation", exact ? "exact" : "limited-memory");
  o.SetStringValue("timing_statistics", "no");
  o.SetStringValue("linear_solver", "pardiso");
  o.SetStringValue("pardisolib", kkt);
  o.SetNumericValue("bound_push", 0.1);
  o.SetNumericValue("bound_frac", 0.1);
  if (exact) {
    o.SetIntegerValue("min_refinement_steps", 0);
    o.SetNumericValue("barrier_tol_factor", 200.0);
    o.SetNumericValue("mu_linear_decrease_factor", 0.1);
    o.SetNumericValue("constr_mult_init_max", 0.0);
    o.SetStringValue("fast_step_computation", "yes");
  }
  if (strict) {
    o.SetNumericValue("constr_viol_tol", 1e-9);
    o.SetNumericValue("bound_relax_factor", 0.0);
  } else if (exact) {
    o.SetNumericValue("obj_scaling_factor", 10.0);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: train KKT_LIBRARY\n");
    return 2;
  }
  const std::string kkt = argv[1];
  SmartPtr<Push> push = new Push();
  int warm = 0;
  for (int variant = 0; variant < 4; ++variant) {
    const bool exact = variant != 3;
    const bool strict = variant == 2;
    SmartPtr<IpoptApplication> app = IpoptApplicationFactory();
    app->RethrowNonIpoptException(true);
    set_options(*app->Options(), kkt, exact, strict);
    if (app->Initialize() != Solve_Succeeded) return 1;
    const int tasks = exact ? 40 : 8;
    for (int run = 0; run < tasks; ++run) {
      const double distance = 0.1 + 0.9 * ((run * 7) % 10) / 9.0;
      const double turn = M_PI / 4.0 * ((run * 3) % 5) / 4.0;
      push->task = {{distance, 0.2 * ((run % 3) - 1), turn},
                    1.0 + (run % 4) * 3.0, 0.05 + 0.05 * (run % 3),
                    run % 2 == 0 ? 2.0 : 8.0, 2.0, 0.5,
                    0.3 + 0.1 * (run % 3), 0.2 + 0.05 * (run % 4)};
      push->start_x.clear();
      app->Options()->SetStringValue("warm_start_init_point", "no");
      const ApplicationReturnStatus status =
          run == 0 ? app->OptimizeTNLP(push) : app->ReOptimizeTNLP(push);
      // A re-solve from this solution of a slightly moved goal, as the planner's replanning
      // does.
      if (exact && status == Solve_Succeeded && run % 4 == 0) {
        push->start_x = push->solution;
        push->task.goal[0] += 0.05;
        app->Options()->SetStringValue("warm_start_init_point", "yes");
        app->ReOptimizeTNLP(push);
        ++warm;
      }
    }
  }
  std::printf("train: %d of %d solves converged (%d warm starts)\n", push->converged,
              push->solves, warm);
  return 0;
}
