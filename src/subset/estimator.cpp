// Subset simulation (include/slung/subset/estimator.hpp).
#include <slung/subset/estimator.hpp>

#include <slung/sweep/design.hpp>

#include <boost/math/distributions/normal.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace slung::subset {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double standard_normal(sweep::RunStream& r) {
  static const boost::math::normal_distribution<double> phi;
  return boost::math::quantile(phi, r.uniform());
}

}  // namespace

std::size_t seeds_per_level(const Settings& s) {
  return static_cast<std::size_t>(std::llround(s.p0 * double(s.samples_per_level)));
}

std::string check(const Settings& s, std::size_t dims) {
  if (dims == 0) return "no dimensions to sample";
  if (s.samples_per_level < 1) return "samples_per_level must be at least 1";
  if (!(s.p0 > 0.0 && s.p0 <= 0.5)) return "p0 must be in (0, 0.5]";
  const double nc = s.p0 * double(s.samples_per_level);
  if (std::fabs(nc - std::round(nc)) > 1e-9 * std::max(1.0, nc) || std::llround(nc) < 1)
    return "p0 x samples_per_level (the seeds of each level) must be a whole number >= 1";
  if (s.max_levels < 1) return "max_levels must be at least 1";
  if (!(s.proposal_std > 0.0) || !std::isfinite(s.proposal_std)) return "proposal_std must be a finite number > 0";
  return "";
}

std::size_t max_runs(const Settings& s) {
  return s.samples_per_level + (s.max_levels - 1) * (s.samples_per_level - seeds_per_level(s));
}

std::uint64_t stream_seed(std::uint64_t seed, std::size_t level, std::size_t chain, std::size_t step) {
  return sweep::run_seed(sweep::run_seed(sweep::run_seed(seed, level), chain), step);
}

Estimator::Estimator(std::size_t dims, const Settings& settings) : dims_(dims), s_(settings), threshold_(kInf) {
  const std::string why = check(settings, dims);
  if (!why.empty()) throw std::invalid_argument("subset simulation: " + why);
  nc_ = seeds_per_level(s_);
  start_level0();
}

void Estimator::start_level0() {
  const std::size_t n = s_.samples_per_level;
  batch_.assign(n, Point{});
  for (std::size_t i = 0; i < n; ++i) {
    sweep::RunStream r(stream_seed(s_.seed, 0, i, 0));
    Point& p = batch_[i];
    p.level = 0;
    p.chain = i;
    p.step = 0;
    p.u.resize(dims_);
    for (double& x : p.u) x = standard_normal(r);
  }
  lengths_.assign(n, 1);  // level 0: N chains of one sample (so γ_0 = 0)
  chains_.assign(n, {});
}

void Estimator::give(const std::vector<double>& margins) {
  if (done_) throw std::invalid_argument("subset simulation: margins given after the end");
  if (margins.size() != batch_.size())
    throw std::invalid_argument("subset simulation: " + std::to_string(margins.size()) + " margins for a batch of " +
                                std::to_string(batch_.size()));
  level_runs_ += margins.size();
  result_.runs += margins.size();
  for (std::size_t k = 0; k < batch_.size(); ++k) {
    const double g = std::isnan(margins[k]) ? -kInf : margins[k];
    const std::size_t c = batch_[k].chain;
    if (level_ == 0) {
      chains_[c].push_back(State{batch_[k].u, g});
    } else if (g <= threshold_) {
      chains_[c].push_back(State{batch_[k].u, g});
      ++moves_;
    } else {
      chains_[c].push_back(chains_[c].back());
    }
  }
  batch_.clear();
  if (level_ == 0) finish_level();
  else propose();
}

void Estimator::propose() {
  const std::size_t longest = *std::max_element(lengths_.begin(), lengths_.end());
  while (batch_.empty()) {
    if (step_ + 1 >= longest) {
      finish_level();
      return;
    }
    ++step_;
    for (std::size_t c = 0; c < chains_.size(); ++c) {
      if (lengths_[c] <= step_) continue;
      const State cur = chains_[c].back();
      sweep::RunStream r(stream_seed(s_.seed, level_, c, step_));
      std::vector<double> cand = cur.u;
      bool moved = false;
      for (std::size_t k = 0; k < dims_; ++k) {
        // Modified Metropolis (Au & Beck 2001 §4): a component's candidate is
        // kept with probability min(1, φ(ξ)/φ(u)); two draws per component, always.
        const double xi = cur.u[k] + s_.proposal_std * standard_normal(r);
        const double ratio = std::exp(-0.5 * (xi * xi - cur.u[k] * cur.u[k]));
        if (r.uniform() < ratio) {
          cand[k] = xi;
          moved = moved || xi != cur.u[k];
        }
      }
      if (!moved) {
        chains_[c].push_back(cur);  // the candidate is the current state: nothing to run
        continue;
      }
      Point p;
      p.level = level_;
      p.chain = c;
      p.step = step_;
      p.u = std::move(cand);
      batch_.push_back(std::move(p));
    }
  }
}

void Estimator::finish_level() {
  const std::size_t n = s_.samples_per_level;
  // The level's samples in order: chain by chain, each chain's states in order.
  std::vector<const State*> all;
  all.reserve(n);
  for (const auto& ch : chains_)
    for (const State& st : ch) all.push_back(&st);
  std::vector<std::size_t> order(all.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return all[a]->g < all[b]->g; });
  std::size_t n_f = 0;
  for (const State* st : all) n_f += st->g <= 0.0;

  Level lv;
  lv.threshold = threshold_;
  lv.runs = level_runs_;
  lv.moves = moves_;
  lv.steps = level_ == 0 ? 0 : n - nc_;
  const bool last = n_f >= nc_ || level_ + 1 >= s_.max_levels;
  // The failure indicator of the level's samples at the next threshold: for
  // an intermediate level the Nc seeds (so P_j = p0 exactly, ties included).
  std::vector<char> hit(all.size(), 0);
  if (last) {
    lv.next_threshold = 0.0;
    for (std::size_t i = 0; i < all.size(); ++i) hit[i] = all[i]->g <= 0.0;
    lv.probability = double(n_f) / double(n);
  } else {
    lv.next_threshold = all[order[nc_ - 1]]->g;
    for (std::size_t i = 0; i < nc_; ++i) hit[order[i]] = 1;
    lv.probability = double(nc_) / double(n);
  }
  // γ_j (Au & Beck 2001 eq. 29): R(k) over the sample pairs k apart in a chain.
  const double p = lv.probability;
  const double var = p * (1.0 - p);
  double gamma = 0.0;
  if (var > 0.0) {
    std::vector<std::size_t> start(chains_.size());
    std::size_t pos = 0, longest = 0;
    for (std::size_t c = 0; c < chains_.size(); ++c) {
      start[c] = pos;
      pos += chains_[c].size();
      longest = std::max(longest, chains_[c].size());
    }
    for (std::size_t k = 1; k < longest; ++k) {
      std::size_t pairs = 0, both = 0;
      for (std::size_t c = 0; c < chains_.size(); ++c) {
        const std::size_t len = chains_[c].size();
        for (std::size_t l = 0; l + k < len; ++l) {
          ++pairs;
          both += hit[start[c] + l] && hit[start[c] + l + k];
        }
      }
      if (pairs == 0) continue;
      const double rho = (double(both) / double(pairs) - p * p) / var;
      gamma += 2.0 * double(pairs) / double(n) * rho;
    }
  }
  lv.gamma = gamma;
  lv.cov = p > 0.0 ? std::sqrt(std::max(0.0, (1.0 - p) / (p * double(n)) * (1.0 + gamma))) : kInf;
  result_.levels.push_back(lv);

  double pf = 1.0, d2 = 0.0, d1 = 0.0;
  for (const Level& l : result_.levels) {
    pf *= l.probability;
    d2 += l.cov * l.cov;
    d1 += l.cov;
  }
  result_.p_f = pf;
  result_.cov = std::sqrt(d2);
  result_.cov_upper = d1;
  result_.failures = n_f;
  if (last) {
    result_.converged = n_f >= nc_;
    done_ = true;
    chains_.clear();
    return;
  }
  // The next level: chain c seeded by the c-th smallest margin; lengths add up to N.
  std::vector<std::vector<State>> next(nc_);
  lengths_.assign(nc_, n / nc_);
  for (std::size_t c = 0; c < nc_; ++c) {
    next[c].push_back(*all[order[c]]);
    if (c < n % nc_) ++lengths_[c];
  }
  chains_ = std::move(next);
  threshold_ = lv.next_threshold;
  ++level_;
  step_ = 0;
  moves_ = 0;
  level_runs_ = 0;
  propose();
}

Result estimate(std::size_t dims, const Settings& settings,
                const std::function<double(const std::vector<double>&)>& margin) {
  Estimator e(dims, settings);
  std::vector<double> g;
  while (!e.done()) {
    g.clear();
    for (const Point& p : e.batch()) g.push_back(margin(p.u));
    e.give(g);
  }
  return e.result();
}

}  // namespace slung::subset
