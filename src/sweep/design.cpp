// Unit-cube designs and inverse-CDF distributions (include/slung/sweep/design.hpp).
#include <slung/json_input.hpp>
#include <slung/scenario.hpp>
#include <slung/sweep/design.hpp>
#include <slung/number_text.hpp>

#include <slung/dynamics/rbf.hpp>
#include <slung/sweep/spec_keys.hpp>

#include <boost/math/distributions/lognormal.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/random/sobol.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <random>
#include <sstream>
#include <string_view>

namespace slung::sweep {

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::uint64_t run_seed(std::uint64_t spec_seed, std::size_t index) {
  // The state after `index` steps is spec_seed + index·γ; one more step gives output index.
  std::uint64_t state = spec_seed + static_cast<std::uint64_t>(index) * 0x9E3779B97F4A7C15ULL;
  return splitmix64(state);
}

struct RunStream::State {
  std::mt19937_64 engine;
};

RunStream::RunStream(std::uint64_t seed) : state_(std::make_shared<State>()) {
  state_->engine.seed(seed);
}

double RunStream::uniform() {
  return (static_cast<double>(state_->engine() >> 11) + 0.5) * 0x1p-53;
}

std::uint64_t RunStream::below(std::uint64_t n) {
  // Rejection sampling on the top of the range keeps it exactly uniform.
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % n;
  std::uint64_t x;
  do {
    x = state_->engine();
  } while (x >= limit);
  return x % n;
}

namespace {

std::uint64_t nth_prime(std::size_t k) {
  static const std::vector<std::uint64_t> primes = [] {
    std::vector<std::uint64_t> p;
    const std::size_t n = 40000;  // the primes below it: > 4000 dimensions
    std::vector<bool> composite(n, false);
    for (std::size_t i = 2; i < n; ++i) {
      if (composite[i]) continue;
      p.push_back(i);
      for (std::size_t j = i * i; j < n; j += i) composite[j] = true;
    }
    return p;
  }();
  if (k >= primes.size()) throw std::out_of_range("halton: too many dimensions");
  return primes[k];
}

double sobol_unit(std::uint64_t x) { return static_cast<double>(x) * 0x1p-64; }

// Keeps inverse CDFs finite for coordinates that are exactly 0 (none of the
// methods produce 0, but a user-built design might).
double clamp_open(double u) {
  constexpr double eps = 0x1p-60;
  return std::min(std::max(u, eps), 1.0 - 0x1p-53);
}

}  // namespace

double halton(std::uint64_t index, std::size_t dim) {
  return radical_inverse(static_cast<int>(nth_prime(dim)), static_cast<long>(index));  // the RBF centres' sequence
}

const char* to_string(Method m) {
  switch (m) {
    case Method::monte_carlo: return "monte_carlo";
    case Method::lhs: return "lhs";
    case Method::sobol: return "sobol";
    case Method::halton: return "halton";
    case Method::saltelli: return "saltelli";
    case Method::morris: return "morris";
  }
  return "?";
}

Method method_from_string(const std::string& s, const std::string& path) {
  for (Method m : {Method::monte_carlo, Method::lhs, Method::sobol, Method::halton, Method::saltelli,
                   Method::morris})
    if (s == to_string(m)) return m;
  throw InputError(path, "unknown method \"" + shorten(s) +
                             "\"; expected one of monte_carlo, lhs, sobol, halton, saltelli, morris");
}

UnitDesign::UnitDesign(Method method, std::size_t dims, std::size_t samples, std::uint64_t design_seed,
                       MorrisOptions morris)
    : method_(method), dims_(dims), samples_(samples), seed_(design_seed), morris_(std::move(morris)) {
  if (method_ == Method::morris) {
    if (morris_.factor_of_dim.empty()) {
      morris_.factor_of_dim.resize(dims_);
      for (std::size_t d = 0; d < dims_; ++d) morris_.factor_of_dim[d] = d;
      morris_.factors = dims_;
    }
    if (morris_.levels < 2 || morris_.levels % 2 != 0)
      throw InputError("random.levels", "must be an even number >= 2, got " + std::to_string(morris_.levels));
    if (morris_.factor_of_dim.size() != dims_ || morris_.factors == 0)
      throw std::logic_error("UnitDesign: morris factor_of_dim has the wrong size");
    for (std::size_t f : morris_.factor_of_dim)
      if (f >= morris_.factors) throw std::logic_error("UnitDesign: morris factor out of range");
  }
  if (method_ == Method::sobol || method_ == Method::saltelli) {
    const std::size_t sd = method_ == Method::saltelli ? 2 * dims_ : dims_;
    try {
      boost::random::sobol probe(std::max<std::size_t>(sd, 1));
    } catch (const std::exception&) {
      throw InputError("random.vary", "too many dimensions for the Sobol sequence (" +
                                          std::to_string(sd) + ")");
    }
  }
  if (method_ == Method::lhs && dims_ > 0 && samples_ > 0) {
    // The permutation table is built here, before the run count is checked: bound it first.
    constexpr std::size_t kMaxCells = std::size_t(1) << 24;  // 64 MiB
    if (samples_ > kMaxCells / dims_)
      throw InputError("random.samples", "lhs needs a table of samples x dimensions = " + std::to_string(samples_) +
                                             " x " + std::to_string(dims_) + " entries, more than the limit of 2^24 (" +
                                             std::to_string(kMaxCells) + "); use sobol or fewer samples");
    auto perm = std::make_shared<std::vector<std::uint32_t>>(dims_ * samples_);
    // Its own stream, distinct from every run stream (those are SplitMix64 outputs).
    RunStream rng(design_seed ^ 0x4C48535F5045524DULL);  // "LHS_PERM"
    for (std::size_t k = 0; k < dims_; ++k) {
      std::uint32_t* p = perm->data() + k * samples_;
      for (std::size_t i = 0; i < samples_; ++i) p[i] = static_cast<std::uint32_t>(i);
      for (std::size_t i = samples_ - 1; i > 0; --i)  // Fisher–Yates
        std::swap(p[i], p[rng.below(i + 1)]);
    }
    perm_ = std::move(perm);
  }
}

std::size_t UnitDesign::rows() const {
  if (method_ == Method::morris) return samples_ * (morris_.factors + 1);
  return method_ == Method::saltelli ? samples_ * (dims_ + 2) : samples_;
}

double UnitDesign::morris_delta() const {
  const double p = static_cast<double>(morris_.levels);
  return p / (2.0 * (p - 1.0));
}

UnitDesign::MorrisPath UnitDesign::morris_path(std::size_t trajectory) const {
  // Its own stream per trajectory, from (design seed, t) alone: random access,
  // the same for any thread count, shard or resume.
  RunStream rng(run_seed(seed_ ^ 0x4D4F525249535452ULL, trajectory));  // "MORRISTR"
  MorrisPath m;
  const std::size_t half = morris_.levels / 2;  // x* + Δ ≤ 1: level index ≤ p/2 − 1
  m.base.resize(dims_);
  m.dir.resize(dims_);
  for (std::size_t d = 0; d < dims_; ++d) {
    m.base[d] = static_cast<std::size_t>(rng.below(half));
    m.dir[d] = rng.below(2) == 0 ? 1 : -1;
  }
  m.order.resize(morris_.factors);
  for (std::size_t i = 0; i < m.order.size(); ++i) m.order[i] = i;
  for (std::size_t i = m.order.size() - 1; i > 0; --i)  // Fisher–Yates
    std::swap(m.order[i], m.order[rng.below(i + 1)]);
  return m;
}

std::int64_t UnitDesign::morris_factor(std::size_t row) const {
  const std::size_t m = morris_step(row);
  if (m == 0) return -1;
  return static_cast<std::int64_t>(morris_path(morris_trajectory(row)).order[m - 1]);
}

std::int64_t UnitDesign::morris_direction(std::size_t row) const {
  const std::size_t m = morris_step(row);
  if (m == 0) return 0;
  const MorrisPath path = morris_path(morris_trajectory(row));
  const std::size_t f = path.order[m - 1];
  for (std::size_t d = 0; d < dims_; ++d)
    if (morris_.factor_of_dim[d] == f) return path.dir[d];
  return 0;
}

void UnitDesign::point(std::size_t row, std::uint64_t stream_seed, double* u) const {
  switch (method_) {
    case Method::monte_carlo: {
      RunStream rng(stream_seed);
      for (std::size_t k = 0; k < dims_; ++k) u[k] = rng.uniform();
      return;
    }
    case Method::lhs: {
      RunStream rng(stream_seed);
      const double n = static_cast<double>(samples_);
      for (std::size_t k = 0; k < dims_; ++k) {
        const double s = (*perm_)[k * samples_ + row];
        // Jitter in (0,1) keeps the point strictly inside its stratum.
        u[k] = std::min((s + rng.uniform()) / n, std::nextafter((s + 1.0) / n, 0.0));
      }
      return;
    }
    case Method::sobol: {
      boost::random::sobol gen(dims_);
      gen.discard(static_cast<boost::uintmax_t>(row) * dims_);
      for (std::size_t k = 0; k < dims_; ++k) u[k] = sobol_unit(gen());
      return;
    }
    case Method::halton:
      for (std::size_t k = 0; k < dims_; ++k) u[k] = halton(row + 1, k);
      return;
    case Method::saltelli: {
      const std::size_t j = saltelli_sample(row), b = saltelli_block(row);
      boost::random::sobol gen(2 * dims_);
      // Point 0 of Boost's sequence is (1/2, ..., 1/2): A_0 = B_0 would make
      // every row of sample 0 the same run, so base sample j takes point j+1.
      gen.discard(static_cast<boost::uintmax_t>(j + 1) * 2 * dims_);
      std::vector<double> ab(2 * dims_);
      for (double& x : ab) x = sobol_unit(gen());
      for (std::size_t k = 0; k < dims_; ++k) {
        const bool from_b = b == 1 || (b >= 2 && k == b - 2);
        u[k] = from_b ? ab[dims_ + k] : ab[k];
      }
      return;
    }
    case Method::morris: {
      const MorrisPath path = morris_path(morris_trajectory(row));
      const std::size_t m = morris_step(row);
      std::vector<bool> moved(morris_.factors, false);
      for (std::size_t i = 0; i < m; ++i) moved[path.order[i]] = true;
      const double step = 1.0 / static_cast<double>(morris_.levels - 1);
      const std::size_t up = morris_.levels / 2;  // Δ in level indices: p/2
      for (std::size_t k = 0; k < dims_; ++k) {
        // low x*, high x* + Δ; start low going up (+1), high going down (−1)
        const bool high = (path.dir[k] < 0) != moved[morris_.factor_of_dim[k]];
        u[k] = static_cast<double>(path.base[k] + (high ? up : 0)) * step;
      }
      return;
    }
  }
}

std::vector<double> UnitDesign::point(std::size_t row, std::uint64_t stream_seed) const {
  std::vector<double> u(dims_);
  point(row, stream_seed, u.data());
  return u;
}

// ---------------------------------------------------------------- distributions

const char* Distribution::kind_name() const {
  switch (kind) {
    case Kind::uniform: return "uniform";
    case Kind::normal: return "normal";
    case Kind::lognormal: return "lognormal";
    case Kind::loguniform: return "loguniform";
    case Kind::choice: return "choice";
  }
  return "?";
}

double Distribution::quantile(std::size_t c, double u) const {
  u = clamp_open(u);
  switch (kind) {
    case Kind::uniform:
      return a[c] + u * (b[c] - a[c]);
    case Kind::loguniform:
      return std::exp(std::log(a[c]) + u * (std::log(b[c]) - std::log(a[c])));
    case Kind::normal: {
      const boost::math::normal_distribution<double> nd(a[c], b[c]);
      if (std::isinf(lo[c]) && std::isinf(hi[c])) return boost::math::quantile(nd, u);
      // Truncated: the quantile of the truncated range's share of the CDF.
      const double f_lo = std::isinf(lo[c]) ? 0.0 : boost::math::cdf(nd, lo[c]);
      const double f_hi = std::isinf(hi[c]) ? 1.0 : boost::math::cdf(nd, hi[c]);
      const double p = f_lo + u * (f_hi - f_lo);
      if (!(p > 0.0 && p < 1.0) || f_hi - f_lo < 1e-300) return lo[c] + u * (hi[c] - lo[c]);
      return std::clamp(boost::math::quantile(nd, p), lo[c], hi[c]);
    }
    case Kind::lognormal:
      return boost::math::quantile(boost::math::lognormal_distribution<double>(a[c], b[c]), u);
    case Kind::choice:
      break;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

nlohmann::json Distribution::value(const double* u) const {
  if (kind == Kind::choice) {
    const std::size_t n = choices.size();
    const auto i = std::min(static_cast<std::size_t>(clamp_open(u[0]) * static_cast<double>(n)), n - 1);
    return choices[i];
  }
  auto one = [&](std::size_t c) -> nlohmann::json {
    if (!integer) return quantile(c, u[c]);
    if (kind == Kind::uniform) {  // discrete uniform on {lo..hi}
      const double span = b[c] - a[c] + 1.0;
      const double x = std::floor(a[c] + clamp_open(u[c]) * span);
      return static_cast<std::int64_t>(std::min(x, b[c]));
    }
    return static_cast<std::int64_t>(std::llround(quantile(c, u[c])));
  };
  if (!vector) return one(0);
  nlohmann::json arr = nlohmann::json::array();
  for (std::size_t c = 0; c < components; ++c) arr.push_back(one(c));
  return arr;
}

namespace {

std::string type_name(const nlohmann::json& j) { return j.type_name(); }

// A bound: a number (all components) or an array of `n` numbers.
std::vector<double> bound(const nlohmann::json& j, const std::string& path, std::size_t n,
                          bool vector) {
  if (j.is_number()) return std::vector<double>(n, j.get<double>());
  if (j.is_array()) {
    if (!vector)
      throw InputError(path, "expected a number (the parameter is a scalar), got an array");
    if (j.size() != n)
      throw InputError(path, "expected a number or a list of " + std::to_string(n) +
                                 " numbers (one per component), got " + std::to_string(j.size()));
    std::vector<double> v;
    for (std::size_t i = 0; i < n; ++i) {
      if (!j[i].is_number())
        throw InputError(path + "." + std::to_string(i), "expected a number, got " + type_name(j[i]));
      v.push_back(j[i].get<double>());
    }
    return v;
  }
  throw InputError(path, std::string("expected a number") + (vector ? " or a list of numbers" : "") +
                             ", got " + type_name(j));
}

void check_finite(const std::vector<double>& v, const std::string& path) {
  for (double x : v)
    if (!std::isfinite(x)) throw InputError(path, "must be finite");
}

// [low, high] pair → two bound vectors; low < high per component.
void low_high(const nlohmann::json& j, const std::string& path, std::size_t n, bool vector,
              std::vector<double>& lo, std::vector<double>& hi) {
  if (!j.is_array() || j.size() != 2)
    throw InputError(path, "expected [low, high], got " +
                               (j.is_array() ? "a list of " + std::to_string(j.size()) : type_name(j)));
  lo = bound(j[0], path + ".0", n, vector);
  hi = bound(j[1], path + ".1", n, vector);
  check_finite(lo, path + ".0");
  check_finite(hi, path + ".1");
  for (std::size_t c = 0; c < n; ++c)
    if (!(lo[c] < hi[c]))
      throw InputError(path, "low must be < high, got low = " + format_number(lo[c]) + ", high = " + format_number(hi[c]) +
                                 (n > 1 ? " (component " + std::to_string(c) + ")" : ""));
}

// `block` names the object in the spec's key table (spec_keys.hpp), which the schema is built from.
void only_keys(const nlohmann::json& j, const std::string& path, std::string_view block) {
  const std::vector<std::string> keys = sweep_spec_block(block).names();
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(keys.begin(), keys.end(), it.key()) == keys.end()) {
      std::string list;
      for (const std::string& k : keys) list += (list.empty() ? "" : ", ") + k;
      throw InputError(path + "." + it.key(), "unknown key; expected one of " + list);
    }
  }
}

}  // namespace

Distribution parse_distribution(const nlohmann::json& j, const std::string& path,
                                std::size_t components, bool vector, bool integer) {
  static const char* kinds = "uniform, normal, lognormal, loguniform, choice";
  if (!j.is_object() || j.size() != 1)
    throw InputError(path, std::string("expected an object with exactly one of ") + kinds +
                               ", e.g. {\"uniform\": [0.8, 1.2]}");
  Distribution d;
  d.components = components;
  d.vector = vector;
  d.integer = integer;
  const std::string kind = j.begin().key();
  const nlohmann::json& p = j.begin().value();
  const std::string ppath = path + "." + kind;
  const double inf = std::numeric_limits<double>::infinity();
  if (kind == "uniform" || kind == "loguniform") {
    d.kind = kind == "uniform" ? Distribution::Kind::uniform : Distribution::Kind::loguniform;
    low_high(p, ppath, components, vector, d.a, d.b);
    if (d.kind == Distribution::Kind::loguniform)
      for (std::size_t c = 0; c < components; ++c)
        if (!(d.a[c] > 0))
          throw InputError(ppath, "a log distribution needs positive values, got low = " + format_number(d.a[c]));
    if (integer) {
      if (d.kind != Distribution::Kind::uniform)
        throw InputError(ppath, "an integer parameter takes `uniform` (integers lo..hi) or `choice`");
      for (std::size_t c = 0; c < components; ++c)
        if (d.a[c] != std::floor(d.a[c]) || d.b[c] != std::floor(d.b[c]))
          throw InputError(ppath, "an integer parameter needs integer bounds");
    }
  } else if (kind == "normal") {
    d.kind = Distribution::Kind::normal;
    if (!p.is_object()) throw InputError(ppath, "expected {\"mean\": ..., \"std\": ...}, got " + type_name(p));
    only_keys(p, ppath, "random.vary.*.normal");
    if (!p.contains("mean")) throw InputError(ppath + ".mean", "missing (the mean)");
    if (!p.contains("std")) throw InputError(ppath + ".std", "missing (the standard deviation)");
    d.a = bound(p["mean"], ppath + ".mean", components, vector);
    d.b = bound(p["std"], ppath + ".std", components, vector);
    check_finite(d.a, ppath + ".mean");
    check_finite(d.b, ppath + ".std");
    for (double s : d.b)
      if (!(s > 0)) throw InputError(ppath + ".std", "must be > 0, got " + format_number(s));
    d.lo.assign(components, -inf);
    d.hi.assign(components, inf);
    if (p.contains("truncate")) {
      low_high(p["truncate"], ppath + ".truncate", components, vector, d.lo, d.hi);
    }
  } else if (kind == "lognormal") {
    d.kind = Distribution::Kind::lognormal;
    if (!p.is_object())
      throw InputError(ppath, "expected {\"mu\": ..., \"sigma\": ...} or {\"median\": ..., \"sigma\": ...}, got " +
                                  type_name(p));
    only_keys(p, ppath, "random.vary.*.lognormal");
    if (p.contains("mu") == p.contains("median"))
      throw InputError(ppath, "give exactly one of `mu` (mean of the log) or `median` (= exp(mu))");
    if (!p.contains("sigma")) throw InputError(ppath + ".sigma", "missing (standard deviation of the log)");
    if (p.contains("mu")) {
      d.a = bound(p["mu"], ppath + ".mu", components, vector);
      check_finite(d.a, ppath + ".mu");
    } else {
      const auto med = bound(p["median"], ppath + ".median", components, vector);
      for (double m : med)
        if (!(m > 0) || !std::isfinite(m))
          throw InputError(ppath + ".median", "a log distribution needs positive values, got " + format_number(m));
      for (double m : med) d.a.push_back(std::log(m));
    }
    d.b = bound(p["sigma"], ppath + ".sigma", components, vector);
    check_finite(d.b, ppath + ".sigma");
    for (double s : d.b)
      if (!(s > 0)) throw InputError(ppath + ".sigma", "must be > 0, got " + format_number(s));
  } else if (kind == "choice") {
    d.kind = Distribution::Kind::choice;
    if (!p.is_array()) throw InputError(ppath, "expected a list of values, got " + type_name(p));
    if (p.empty()) throw InputError(ppath, "must not be empty");
    for (const auto& v : p) d.choices.push_back(v);
  } else {
    throw InputError(path + "." + kind, std::string("unknown distribution; expected one of ") + kinds);
  }
  if (integer && d.kind != Distribution::Kind::choice && d.kind != Distribution::Kind::uniform)
    throw InputError(ppath, "an integer parameter takes `uniform` (integers lo..hi) or `choice`");
  return d;
}

double centered_l2_discrepancy(const std::vector<double>& x, std::size_t d) {
  const std::size_t n = x.size() / d;
  double s1 = 0.0, s2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double p = 1.0;
    for (std::size_t k = 0; k < d; ++k) {
      const double z = std::abs(x[i * d + k] - 0.5);
      p *= 1.0 + 0.5 * z - 0.5 * z * z;
    }
    s1 += p;
    for (std::size_t j = 0; j < n; ++j) {
      double q = 1.0;
      for (std::size_t k = 0; k < d; ++k) {
        const double zi = std::abs(x[i * d + k] - 0.5), zj = std::abs(x[j * d + k] - 0.5);
        q *= 1.0 + 0.5 * zi + 0.5 * zj - 0.5 * std::abs(x[i * d + k] - x[j * d + k]);
      }
      s2 += q;
    }
  }
  const double nn = static_cast<double>(n);
  return std::sqrt(std::pow(13.0 / 12.0, static_cast<double>(d)) - 2.0 / nn * s1 + s2 / (nn * nn));
}

}  // namespace slung::sweep
