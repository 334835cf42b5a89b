#include "formation/core/pairing.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "formation/core/error.hpp"

namespace formation::core {
namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();

// c(k, j) = −log|A_{j,k}|: coordinate k (column k of A) driven by agent j
// (row j of A); +∞ for a zero entry (a forbidden pair).
rmatrix assignment_costs(const cmatrix& a) {
  const Eigen::Index n = a.rows();
  rmatrix c(n, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    for (Eigen::Index j = 0; j < n; ++j) {
      const double m = std::abs(a(j, k));
      c(k, j) = m > 0.0 ? -std::log(m) : infinity;
    }
  }
  return c;
}

std::string list(const std::vector<int>& v) {
  std::ostringstream out;
  out << '{';
  for (std::size_t i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v[i];
  out << '}';
  return out.str();
}

// The assignment's outcome: σ and the potentials u (coordinates), v (agents)
// with c(k, j) − u_k − v_j ≥ 0, = 0 on σ; or the reason none exists.
struct assignment {
  std::vector<int> sigma;
  rvector u, v;
  std::string reason;
};

// Shortest augmenting paths with potentials (Jonker–Volgenant, in the
// e-maxx formulation, 1-based with column 0 as the path's root): each row
// k is added by a Dijkstra search over reduced costs, then the path is
// flipped. O(n³).
assignment solve_assignment(const rmatrix& c, const interrupt& stop) {
  const int n = static_cast<int>(c.rows());
  rvector u = rvector::Zero(n + 1), v = rvector::Zero(n + 1);
  std::vector<int> row_of(static_cast<std::size_t>(n + 1), 0);  // row_of[j]: row matched to j
  std::vector<int> way(static_cast<std::size_t>(n + 1), 0);
  for (int i = 1; i <= n; ++i) {
    stop.check("the pairing's assignment");
    row_of[0] = i;
    int j0 = 0;
    std::vector<double> min_reduced(static_cast<std::size_t>(n + 1), infinity);
    std::vector<char> used(static_cast<std::size_t>(n + 1), 0);
    do {
      used[static_cast<std::size_t>(j0)] = 1;
      const int i0 = row_of[static_cast<std::size_t>(j0)];
      double delta = infinity;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        if (used[uj]) continue;
        const double reduced = c(i0 - 1, j - 1) - u(i0) - v(j);
        if (reduced < min_reduced[uj]) {
          min_reduced[uj] = reduced;
          way[uj] = j0;
        }
        if (min_reduced[uj] < delta) {
          delta = min_reduced[uj];
          j1 = j;
        }
      }
      if (delta == infinity) {
        // Hall's condition fails: the rows of the search tree reach only
        // its columns, one fewer than themselves.
        std::vector<int> rows, cols;
        for (int j = 0; j <= n; ++j) {
          if (!used[static_cast<std::size_t>(j)]) continue;
          rows.push_back(row_of[static_cast<std::size_t>(j)] - 1);
          if (j > 0) cols.push_back(j - 1);
        }
        std::sort(rows.begin(), rows.end());
        std::sort(cols.begin(), cols.end());
        std::ostringstream why;
        why << "no pairing of coordinates and agents has a nonzero product: the columns "
            << list(rows) << " of inverse(Phi) (coordinates) are nonzero only in the rows "
            << list(cols) << " (agents), fewer of them, so inverse(Phi) is structurally "
            << "singular (every term of its determinant is zero)";
        return {{}, {}, {}, why.str()};
      }
      for (int j = 0; j <= n; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        if (used[uj]) {
          u(row_of[uj]) += delta;
          v(j) -= delta;
        } else {
          min_reduced[uj] -= delta;
        }
      }
      j0 = j1;
    } while (row_of[static_cast<std::size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<std::size_t>(j0)];
      row_of[static_cast<std::size_t>(j0)] = row_of[static_cast<std::size_t>(j1)];
      j0 = j1;
    } while (j0 != 0);
  }
  assignment out;
  out.sigma.assign(static_cast<std::size_t>(n), -1);
  for (int j = 1; j <= n; ++j)
    out.sigma[static_cast<std::size_t>(row_of[static_cast<std::size_t>(j)] - 1)] = j - 1;
  out.u = u.tail(n);
  out.v = v.tail(n);
  return out;
}

// Up to `limit` perfect matchings of the bipartite graph `edges` (row k →
// columns), rows taken in order and each choice kept only when the rows
// after it can still be matched (Kuhn's augmenting paths), so that every
// branch ends in a matching.
class matching_enumerator {
 public:
  matching_enumerator(std::vector<std::vector<int>> edges, int limit)
      : edges_(std::move(edges)), limit_(limit), n_(static_cast<int>(edges_.size())) {}

  std::vector<std::vector<int>> run(bool& more) {
    std::vector<int> sigma(static_cast<std::size_t>(n_), -1);
    std::vector<char> taken(static_cast<std::size_t>(n_), 0);
    descend(0, sigma, taken);
    more = more_;
    return std::move(found_);
  }

 private:
  void descend(int k, std::vector<int>& sigma, std::vector<char>& taken) {
    if (k == n_) {
      if (static_cast<int>(found_.size()) < limit_) {
        found_.push_back(sigma);
      } else {
        more_ = true;
      }
      return;
    }
    const auto& options = edges_[static_cast<std::size_t>(k)];
    for (const int j : options) {
      if (more_) return;
      if (taken[static_cast<std::size_t>(j)]) continue;
      taken[static_cast<std::size_t>(j)] = 1;
      sigma[static_cast<std::size_t>(k)] = j;
      if (options.size() == 1 || completable(k + 1, taken)) descend(k + 1, sigma, taken);
      taken[static_cast<std::size_t>(j)] = 0;
      sigma[static_cast<std::size_t>(k)] = -1;
    }
  }

  // Rows first.. can be matched into the columns not taken.
  bool completable(int first, const std::vector<char>& taken) const {
    std::vector<int> owner(static_cast<std::size_t>(n_), -1);
    for (int k = first; k < n_; ++k) {
      std::vector<char> seen(static_cast<std::size_t>(n_), 0);
      if (!augment(k, taken, owner, seen)) return false;
    }
    return true;
  }

  bool augment(int k, const std::vector<char>& taken, std::vector<int>& owner,
               std::vector<char>& seen) const {
    for (const int j : edges_[static_cast<std::size_t>(k)]) {
      const auto uj = static_cast<std::size_t>(j);
      if (taken[uj] || seen[uj]) continue;
      seen[uj] = 1;
      if (owner[uj] < 0 || augment(owner[uj], taken, owner, seen)) {
        owner[uj] = k;
        return true;
      }
    }
    return false;
  }

  std::vector<std::vector<int>> edges_;
  int limit_;
  int n_;
  std::vector<std::vector<int>> found_;
  bool more_ = false;
};

}  // namespace

bool is_permutation(const std::vector<int>& sigma, int n) {
  if (n < 0 || sigma.size() != static_cast<std::size_t>(n)) return false;
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  for (const int s : sigma) {
    if (s < 0 || s >= n || seen[static_cast<std::size_t>(s)]) return false;
    seen[static_cast<std::size_t>(s)] = 1;
  }
  return true;
}

std::vector<int> identity_pairing(int n) {
  std::vector<int> sigma(static_cast<std::size_t>(std::max(n, 0)));
  std::iota(sigma.begin(), sigma.end(), 0);
  return sigma;
}

bool is_identity(const std::vector<int>& sigma) noexcept {
  for (std::size_t k = 0; k < sigma.size(); ++k) {
    if (sigma[k] != static_cast<int>(k)) return false;
  }
  return true;
}

void require_pairing(const std::vector<int>& sigma, int n, const char* field) {
  if (!is_permutation(sigma, n)) {
    throw precondition_error(field, std::string(field) + " must be a permutation of 0.." +
                                        std::to_string(n - 1) + " (" + std::to_string(n) +
                                        " distinct agent indices), got " + list(sigma));
  }
}

cmatrix permuted_rows(const cmatrix& a, const std::vector<int>& sigma) {
  require_pairing(sigma, static_cast<int>(a.rows()), "pairing");
  cmatrix b(a.rows(), a.cols());
  for (Eigen::Index k = 0; k < a.rows(); ++k) b.row(k) = a.row(sigma[static_cast<std::size_t>(k)]);
  return b;
}

cvector apply_pairing(const std::vector<int>& sigma, const cvector& e) {
  cvector out(e.size());
  for (Eigen::Index k = 0; k < e.size(); ++k) out(k) = e(sigma[static_cast<std::size_t>(k)]);
  return out;
}

cvector apply_pairing_transpose(const std::vector<int>& sigma, const cvector& x) {
  cvector out(x.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) out(sigma[static_cast<std::size_t>(k)]) = x(k);
  return out;
}

cmatrix paired_gain(const cmatrix& inverse, const cvector& d, const std::vector<int>& sigma) {
  require_pairing(sigma, static_cast<int>(inverse.rows()), "pairing");
  if (d.size() != inverse.cols()) throw precondition_error("d", "d must have n entries");
  cmatrix k_z(inverse.rows(), inverse.cols());
  for (Eigen::Index k = 0; k < inverse.cols(); ++k) {
    k_z.col(sigma[static_cast<std::size_t>(k)]) = d(k) * inverse.col(k);
  }
  return k_z;
}

double log_pairing_product(const cmatrix& inverse, const std::vector<int>& sigma) {
  require_pairing(sigma, static_cast<int>(inverse.rows()), "pairing");
  double sum = 0.0;
  for (Eigen::Index k = 0; k < inverse.cols(); ++k) {
    sum += std::log(std::abs(inverse(sigma[static_cast<std::size_t>(k)], k)));
  }
  return sum;
}

pairing_matches matched_pairing(const cmatrix& inverse, int max_optima, const interrupt& stop) {
  require_square(inverse, "inverse");
  require_finite(inverse, "inverse");
  if (max_optima < 1) throw precondition_error("max_optima", "max_optima must be at least 1");
  const rmatrix costs = assignment_costs(inverse);
  assignment solved = solve_assignment(costs, stop);
  pairing_matches out;
  if (solved.sigma.empty()) {
    out.reason = std::move(solved.reason);
    return out;
  }
  out.log_product = log_pairing_product(inverse, solved.sigma);
  if (max_optima == 1) {
    out.optima.push_back(std::move(solved.sigma));
    return out;
  }
  // The tight edges, each row's own match first so that the enumeration
  // finds the assignment's optimum first. Reduced costs are relative to
  // the size of the costs, which rounding perturbs in proportion.
  const Eigen::Index n = inverse.rows();
  double scale = 1.0;
  for (Eigen::Index k = 0; k < n; ++k)
    scale = std::max(scale, std::abs(costs(k, solved.sigma[static_cast<std::size_t>(k)])));
  std::vector<std::vector<int>> tight(static_cast<std::size_t>(n));
  for (Eigen::Index k = 0; k < n; ++k) {
    const int own = solved.sigma[static_cast<std::size_t>(k)];
    auto& row = tight[static_cast<std::size_t>(k)];
    row.push_back(own);
    for (Eigen::Index j = 0; j < n; ++j) {
      if (j == own) continue;
      if (costs(k, j) - solved.u(k) - solved.v(j) <= tie_tolerance * scale) {
        row.push_back(static_cast<int>(j));
      }
    }
  }
  out.optima = matching_enumerator(std::move(tight), max_optima).run(out.more_ties);
  return out;
}

}  // namespace formation::core
