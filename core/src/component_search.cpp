#include "component_search.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <numeric>

#include "eigen_kernels.hpp"
#include "formation/core/spectrum.hpp"
#include "search_backtracking.hpp"
#include "sparsity_pattern.hpp"

namespace formation::core::detail {
namespace {

// A set of components as a bit set, and the transitive closure of the
// graph between components (Warshall's algorithm on bit rows).
class component_set {
 public:
  explicit component_set(std::size_t size) : words_((size + 63) / 64, 0) {}
  void insert(std::size_t i) { words_[i / 64] |= std::uint64_t{1} << (i % 64); }
  [[nodiscard]] bool contains(std::size_t i) const {
    return ((words_[i / 64] >> (i % 64)) & 1U) != 0;
  }
  void unite(const component_set& other) {
    for (std::size_t w = 0; w < words_.size(); ++w) words_[w] |= other.words_[w];
  }
  [[nodiscard]] bool meets(const component_set& other) const {
    for (std::size_t w = 0; w < words_.size(); ++w) {
      if ((words_[w] & other.words_[w]) != 0) return true;
    }
    return false;
  }

 private:
  std::vector<std::uint64_t> words_;
};

// reach[x] holds every component reachable from x by one edge or more.
std::vector<component_set> closure(std::vector<component_set> reach) {
  for (std::size_t k = 0; k < reach.size(); ++k) {
    for (auto& row : reach) {
      if (row.contains(k)) row.unite(reach[k]);
    }
  }
  return reach;
}

// min Re λ and max |λ| of a block's spectrum.
struct spread {
  double low = 0.0;
  double high = 0.0;
};

spread spread_of(const cvector& lambda) {
  return {lambda.real().minCoeff(), lambda.cwiseAbs().maxCoeff()};
}

// The eigenvalues of a 2×2 matrix [p q; r s]: the larger root from the
// quadratic formula, the other as det / root (no cancellation).
spread spread_of_2x2(complex p, complex q, complex r, complex s) {
  const complex half_trace = 0.5 * (p + s);
  const complex det = p * s - q * r;
  const complex root = std::sqrt(half_trace * half_trace - det);
  const complex large =
      std::real(std::conj(half_trace) * root) >= 0.0 ? half_trace + root : half_trace - root;
  const complex small = large == complex(0.0) ? complex(0.0) : det / large;
  return {std::min(large.real(), small.real()), std::max(std::abs(large), std::abs(small))};
}

double ratio_of(const spread& s) {
  return s.low > 0.0 ? s.low / s.high : -std::numeric_limits<double>::infinity();
}

// The order among steps whose ρ ties (within 1e-9): a hash of the index
// and the draw's seed. Ties are common: an index that joins no component
// adds the eigenvalue t alone, whichever index it is.
std::uint32_t tie_rank(int index, std::uint32_t seed) {
  std::uint32_t x = static_cast<std::uint32_t>(index) * 2654435761U + seed * 40503U;
  x ^= x >> 15;
  x *= 2246822519U;
  x ^= x >> 13;
  return x;
}

// t on the lattice 2^(q/2).
double lattice_t(int q) { return std::exp2(0.5 * q); }
int lattice_floor(double t) { return static_cast<int>(std::floor(2.0 * std::log2(t))); }

// The trial eigen-solves of one draw, against its budget.
struct work_account {
  double spent = 0.0;
  double budget = 0.0;
};

template <class Scalar>
class component_builder {
  using k = kernels<Scalar>;
  using matrix = typename k::matrix;
  using vector = typename k::vector;

 public:
  component_builder(const cmatrix& a, const pattern& nonzero, const interrupt& stop,
                    component_draw draw, work_account& work)
      : a_(k::from(a)),
        nonzero_(nonzero),
        stop_(stop),
        draw_(draw),
        work_(work),
        tol_(zero_pivot_tolerance(a.cwiseAbs().maxCoeff(), static_cast<int>(a.rows()))) {
    const auto n = static_cast<std::size_t>(a_.rows());
    state_.remaining.resize(n);
    std::iota(state_.remaining.begin(), state_.remaining.end(), 0);
    state_.schur = a_;
    state_.d = vector::Zero(a_.rows());
    state_.component_of.assign(n, -1);
  }

  // Runs the construction from the index `first`; false (with reason) if
  // stuck or over budget. Backtracking as in the greedy search
  // (search_backtracking.hpp).
  bool run(int first, std::string& reason) {
    if (a_(first, first) == Scalar(0.0)) {
      reason = "diagonal entry " + std::to_string(first) + " vanishes";
      return false;
    }
    block_cache& start_cache = cache_[{first}];
    start_cache.pivot = a_(first, first);
    trial start;  // λ = d a_ff = 1
    start.position = first;
    start.indices = {first};
    start.q = 0;
    start.block = {1.0, 1.0};
    start.ratio = 1.0;
    start.cache = &start_cache;
    append(start);
    std::deque<builder_state> history;
    int backtracks_left = std::min(static_cast<int>(a_.rows()), max_backtracks);
    while (!state_.remaining.empty()) {
      const std::optional<trial> best = best_step(reason);
      if (!best && over_budget_) return false;
      const bool stuck = !best;
      const bool collapsed = best && best->ratio < collapse_ratio * state_.ratio;
      const step_verdict verdict =
          judge_step(state_, history, backtracks_left, stuck, collapsed, reason);
      if (verdict == step_verdict::stuck) return false;
      if (verdict == step_verdict::stepped_back) continue;
      append(*best);
    }
    return true;
  }

  [[nodiscard]] cvector diagonal() const {
    cvector d(a_.rows());
    for (Eigen::Index i = 0; i < a_.rows(); ++i) d(i) = complex(state_.d(i));
    return d;
  }
  [[nodiscard]] const std::vector<int>& ordering() const { return state_.chosen; }
  // ρ of DA from the spectra of its components (each solved alone).
  [[nodiscard]] double ratio() const { return state_.ratio; }

 private:
  struct component {
    std::vector<int> indices;
    spread eigenvalues;
    long serial = 0;  // fixes the indices and their d for the whole run
  };
  struct builder_state {
    std::vector<int> chosen;     // S, in order
    std::vector<int> remaining;  // the other indices, in the order of schur's rows
    std::vector<int> banned;     // indices not to be chosen next (after a backtrack)
    vector d;                    // over all indices, zero outside S
    matrix schur;                // Schur complement of A_SS over `remaining`
    std::vector<component> components;
    std::vector<int> component_of;  // per index of S, −1 elsewhere
    double ratio = 1.0;             // ρ of D_S A_SS
  };
  // The spectra of one trial block (an index and the components it joins)
  // at the lattice points tried so far. The serials fix the block, so the
  // entries hold across steps and backtracks; the pivot is the index's
  // Schur pivot when the block was first met.
  struct block_cache {
    Scalar pivot{};
    std::map<int, spread> at;
  };
  // A candidate step: the remaining index at `position` with d = t / s_j,
  // s_j its Schur pivot (the new eigenvalue ≈ t, docs/mathematics.md §3),
  // t = lattice_t(q).
  struct trial {
    Eigen::Index position = -1;
    double ratio = -std::numeric_limits<double>::infinity();
    int q = 0;
    std::vector<std::size_t> merged;  // the components joined to the index
    std::vector<int> indices;         // the new component's indices
    spread others;                    // the spectrum of the other components
    spread block;                     // that of the new component, at t
    block_cache* cache = nullptr;
  };

  // The spectrum of D A over `indices` with d = dj for the index in front,
  // from the scaled form of docs/stabilizers.md §9.
  spread block_spread(const std::vector<int>& indices, Scalar dj) {
    const auto m = static_cast<Eigen::Index>(indices.size());
    vector d(m);
    for (Eigen::Index p = 0; p < m; ++p) d(p) = state_.d(indices[static_cast<std::size_t>(p)]);
    d(0) = dj;
    if (m == 1) {
      const complex lambda = complex(dj * a_(indices[0], indices[0]));
      return {lambda.real(), std::abs(lambda)};
    }
    rvector root;
    vector signed_root;
    split_scaling(d, root, signed_root);
    const matrix b = signed_root.asDiagonal() * a_(indices, indices) * root.asDiagonal();
    if (m == 2) return spread_of_2x2(b(0, 0), b(0, 1), b(1, 0), b(1, 1));
    work_.spent += std::pow(static_cast<double>(m), 3.0);
    return spread_of(k::eigenvalues(b));
  }

  // The step `e` at lattice point q: true (and e's q, ratio and block
  // updated) when its ρ beats e's best so far.
  bool evaluate(trial& e, int q) {
    auto [entry, fresh] = e.cache->at.try_emplace(q);
    if (fresh) entry->second = block_spread(e.indices, Scalar(lattice_t(q)) / e.cache->pivot);
    const spread& block = entry->second;
    const double ratio =
        ratio_of({std::min(block.low, e.others.low), std::max(block.high, e.others.high)});
    if (!(ratio > e.ratio)) return false;
    e.ratio = ratio;
    e.q = q;
    e.block = block;
    return true;
  }

  // The components of D_S A_SS that the index at `position` joins, the
  // trial's indices, the spectrum of the components it leaves alone, and
  // its block's cache.
  trial prepare(Eigen::Index position, const std::vector<component_set>& reach) {
    const std::size_t c = state_.components.size();
    const int j = state_.remaining[static_cast<std::size_t>(position)];
    component_set from_j(c);  // reached from j
    component_set to_j(c);    // reaching j directly
    for (const int q : state_.chosen) {
      const auto x = static_cast<std::size_t>(state_.component_of[static_cast<std::size_t>(q)]);
      if (nonzero_(j, q)) {
        from_j.insert(x);
        from_j.unite(reach[x]);
      }
      if (nonzero_(q, j)) to_j.insert(x);
    }
    trial e;
    e.position = position;
    e.indices = {j};
    e.others = {std::numeric_limits<double>::infinity(), 0.0};
    std::vector<long> key{j};
    for (std::size_t x = 0; x < c; ++x) {
      const component& comp = state_.components[x];
      if (from_j.contains(x) && (to_j.contains(x) || reach[x].meets(to_j))) {
        e.merged.push_back(x);
        e.indices.insert(e.indices.end(), comp.indices.begin(), comp.indices.end());
        key.push_back(comp.serial);
      } else {
        e.others.low = std::min(e.others.low, comp.eigenvalues.low);
        e.others.high = std::max(e.others.high, comp.eigenvalues.high);
      }
    }
    std::sort(key.begin() + 1, key.end());
    auto [entry, fresh] = cache_.try_emplace(std::move(key));
    if (fresh) entry->second.pivot = state_.schur(position, position);
    e.cache = &entry->second;
    return e;
  }

  // The graph between the components of S: an edge x → y for a nonzero
  // a_pq with p in x and q in y.
  std::vector<component_set> reachability() const {
    const std::size_t c = state_.components.size();
    std::vector<component_set> edges(c, component_set(c));
    for (const int p : state_.chosen) {
      const auto x = static_cast<std::size_t>(state_.component_of[static_cast<std::size_t>(p)]);
      for (const int q : state_.chosen) {
        const auto y = static_cast<std::size_t>(state_.component_of[static_cast<std::size_t>(q)]);
        if (x != y && nonzero_(p, q)) edges[x].insert(y);
      }
    }
    return closure(std::move(edges));
  }

  // One remaining index over the draw's grid of t, from a third of the
  // slowest eigenvalue to three times the fastest (the new eigenvalue ≈ t
  // beyond either end only lowers ρ), or at smaller t where none of those is
  // stable (small enough always is, docs/mathematics.md §3).
  void scan(trial& e, const spread& current) {
    const int last = lattice_floor(3.0 * current.high);
    for (int q = lattice_floor(current.low / 3.0); q <= last; q += draw_.grid_spacing) {
      evaluate(e, q);
    }
    const int floor = lattice_floor(1e-12 * current.high);
    for (int q = lattice_floor(current.low / 10.0); !(e.ratio > 0.0) && q > floor; q -= 10) {
      evaluate(e, q);
    }
  }

  // Every remaining index scanned; the three best by ρ (ties in the draw's
  // order) then refine t by factors of 2 and √2, as the greedy search does.
  std::optional<trial> best_step(std::string& reason) {
    const std::vector<component_set> reach = reachability();
    spread current{std::numeric_limits<double>::infinity(), 0.0};
    for (const component& comp : state_.components) {
      current.low = std::min(current.low, comp.eigenvalues.low);
      current.high = std::max(current.high, comp.eigenvalues.high);
    }
    std::vector<trial> trials;
    for (Eigen::Index p = 0; p < state_.schur.rows(); ++p) {
      stop_.check("the stabilizer search");
      const int j = state_.remaining[static_cast<std::size_t>(p)];
      if (std::abs(state_.schur(p, p)) <= tol_ ||
          std::find(state_.banned.begin(), state_.banned.end(), j) != state_.banned.end()) {
        continue;
      }
      trial e = prepare(p, reach);
      scan(e, current);
      if (work_.spent > work_.budget) {
        over_budget_ = true;
        reason = "the component search passed its work budget";
        return std::nullopt;
      }
      if (e.ratio > 0.0) trials.push_back(std::move(e));
    }
    if (trials.empty()) return std::nullopt;
    rank(trials);
    const std::size_t refined = std::min<std::size_t>(trials.size(), 3);
    trial best = std::move(trials.front());
    refine(best);
    for (std::size_t i = 1; i < refined; ++i) {
      refine(trials[i]);
      if (trials[i].ratio > best.ratio) best = std::move(trials[i]);
    }
    return best;
  }

  // By ρ, largest first; those tied with the first in the draw's order.
  void rank(std::vector<trial>& trials) const {
    std::stable_sort(trials.begin(), trials.end(),
                     [](const trial& p, const trial& q) { return p.ratio > q.ratio; });
    const double top = trials.front().ratio;
    const auto tied = std::find_if(trials.begin(), trials.end(),
                                   [&](const trial& p) { return p.ratio < top * (1.0 - 1e-9); });
    auto rank_of = [&](const trial& p) {
      return tie_rank(state_.remaining[static_cast<std::size_t>(p.position)], draw_.tie_seed);
    };
    std::stable_sort(trials.begin(), tied,
                     [&](const trial& p, const trial& q) { return rank_of(p) < rank_of(q); });
  }

  void refine(trial& e) {
    for (const int step : {2, 1}) {  // factors 2 and √2 on the lattice
      for (const int direction : {step, -step}) {
        int moves = 0;
        while (moves < 8 && evaluate(e, e.q + direction)) ++moves;
        if (moves > 0) break;  // improved going this way: the other way is worse
      }
    }
  }

  // Adds the step: d_j, the merged component, and the Schur complement
  // without j.
  void append(const trial& e) {
    builder_state& st = state_;
    const int j = st.remaining[static_cast<std::size_t>(e.position)];
    const Scalar pivot = st.schur(e.position, e.position);
    st.chosen.push_back(j);
    st.d(j) = Scalar(lattice_t(e.q)) / e.cache->pivot;
    st.ratio = e.ratio;
    st.banned.clear();
    std::vector<component> kept;
    for (std::size_t x = 0; x < st.components.size(); ++x) {
      if (std::find(e.merged.begin(), e.merged.end(), x) == e.merged.end()) {
        kept.push_back(std::move(st.components[x]));
      }
    }
    kept.push_back({e.indices, e.block, ++serials_});
    st.components = std::move(kept);
    for (std::size_t x = 0; x < st.components.size(); ++x) {
      for (const int i : st.components[x].indices) {
        st.component_of[static_cast<std::size_t>(i)] = static_cast<int>(x);
      }
    }
    const Eigen::Index r = st.schur.rows();
    const matrix updated = st.schur - st.schur.col(e.position) * (st.schur.row(e.position) / pivot);
    std::vector<Eigen::Index> keep;
    keep.reserve(static_cast<std::size_t>(r - 1));
    for (Eigen::Index i = 0; i < r; ++i) {
      if (i != e.position) keep.push_back(i);
    }
    st.schur = updated(keep, keep);
    st.remaining.erase(st.remaining.begin() + e.position);
  }

  matrix a_;
  const pattern& nonzero_;
  const interrupt& stop_;
  component_draw draw_;
  work_account& work_;
  double tol_;
  bool over_budget_ = false;
  long serials_ = 0;
  std::map<std::vector<long>, block_cache> cache_;  // key: the index, then the serials
  builder_state state_;
};

}  // namespace

bool has_structural_zeros(const cmatrix& a) {
  const pattern nonzero = nonzero_pattern(a);
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      if (i != j && !nonzero(i, j)) return true;
    }
  }
  return false;
}

template <class Scalar>
std::optional<component_d> component_search(const cmatrix& a, const interrupt& stop,
                                            std::string& reason) {
  // As the greedy search: largest |a_jj| first, a few starts before failing.
  std::vector<int> starts(static_cast<std::size_t>(a.rows()));
  std::iota(starts.begin(), starts.end(), 0);
  std::stable_sort(starts.begin(), starts.end(),
                   [&](int p, int q) { return std::abs(a(p, p)) > std::abs(a(q, q)); });
  starts.resize(std::min<std::size_t>(starts.size(), 3));
  const pattern nonzero = nonzero_pattern(a);
  const double budget = component_work_per_n3 * std::pow(static_cast<double>(a.rows()), 3.0);
  std::optional<component_d> best;
  for (const component_draw draw : component_draws) {
    work_account work{0.0, budget};  // the starts of one draw share it
    for (const int first : starts) {
      component_builder<Scalar> builder(a, nonzero, stop, draw, work);
      if (builder.run(first, reason)) {
        if (!best || builder.ratio() > best->ratio) {
          best = component_d{builder.diagonal(), builder.ordering(), builder.ratio()};
        }
        break;
      }
      if (work.spent > work.budget) return best;
    }
  }
  return best;
}

template std::optional<component_d> component_search<double>(const cmatrix&, const interrupt&,
                                                             std::string&);
template std::optional<component_d> component_search<complex>(const cmatrix&, const interrupt&,
                                                              std::string&);

}  // namespace formation::core::detail
