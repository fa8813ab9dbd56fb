// Statistics over runs (include/slung/sweep/statistics.hpp, definitions there).
#include <slung/scenario.hpp>
#include <slung/scenario_schema.hpp>
#include <slung/sweep/statistics.hpp>

#include <slung/number_text.hpp>

#include <boost/math/special_functions/beta.hpp>
#include <boost/math/statistics/univariate_statistics.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace slung::stats {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool has_nan(const std::vector<double>& v) {
  return std::any_of(v.begin(), v.end(), [](double x) { return std::isnan(x); });
}

[[noreturn]] void fail(const std::string& source, const std::string& path, const std::string& msg) {
  throw InputError::in(source, path, msg);
}


}  // namespace

double number_at(const nlohmann::json& obj, const char* key, const std::string& path, const std::string& source) {
  const auto& v = obj[key];
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    fail(source, path + "." + key, "expected a finite number, got " + v.dump());
  return v.get<double>();
}

double mean(const std::vector<double>& v) {
  if (v.empty() || has_nan(v)) return kNaN;
  return boost::math::statistics::mean(v);
}

double max(const std::vector<double>& v) {
  if (v.empty() || has_nan(v)) return kNaN;
  return *std::max_element(v.begin(), v.end());
}

double min(const std::vector<double>& v) {
  if (v.empty() || has_nan(v)) return kNaN;
  return *std::min_element(v.begin(), v.end());
}

double quantile(std::vector<double> v, double q) {
  if (v.empty() || has_nan(v) || !(q >= 0.0 && q <= 1.0)) return kNaN;
  const double h = q * double(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(lo), v.end());
  const double a = v[lo];
  // After nth_element the next order statistic is the least of the rest.
  const double b = hi == lo ? a : *std::min_element(v.begin() + static_cast<long>(hi), v.end());
  return a + (h - double(lo)) * (b - a);
}

double cvar(std::vector<double> v, double alpha) {
  if (v.empty() || has_nan(v) || !(alpha >= 0.0 && alpha < 1.0)) return kNaN;
  std::sort(v.begin(), v.end(), std::greater<double>());
  const double m = (1.0 - alpha) * double(v.size());  // values in the tail, > 0
  const auto whole = std::min(static_cast<std::size_t>(std::floor(m)), v.size());
  double sum = 0.0;
  for (std::size_t k = 0; k < whole; ++k) sum += v[k];
  if (whole < v.size()) sum += (m - double(whole)) * v[whole];
  return sum / m;
}

std::size_t failures(const std::vector<RunStatus>& statuses) {
  return static_cast<std::size_t>(std::count_if(statuses.begin(), statuses.end(), [](RunStatus s) {
    return s != RunStatus::ok && s != RunStatus::not_run;
  }));
}

std::size_t runs_done(const std::vector<RunStatus>& statuses) {
  return static_cast<std::size_t>(
      std::count_if(statuses.begin(), statuses.end(), [](RunStatus s) { return s != RunStatus::not_run; }));
}

double failure_rate(const std::vector<RunStatus>& statuses) {
  const std::size_t done = runs_done(statuses);
  if (done == 0) return kNaN;
  return double(failures(statuses)) / double(done);
}

double upper_limit(double k, double n, double c) {
  if (!(n > 0.0) || !(k >= 0.0) || k > n || !(c > 0.0 && c < 1.0)) return kNaN;
  if (k >= n) return 1.0;
  return boost::math::ibeta_inv(k + 1.0, n - k, c);
}

double lower_limit(double k, double n, double c) {
  if (!(n > 0.0) || !(k >= 0.0) || k > n || !(c > 0.0 && c < 1.0)) return kNaN;
  if (k <= 0.0) return 0.0;
  return boost::math::ibeta_inv(k, n - k + 1.0, 1.0 - c);
}

Interval failure_interval(std::size_t k, std::size_t n, double confidence) {
  const double each = 0.5 * (1.0 + confidence);
  return {lower_limit(double(k), double(n), each), upper_limit(double(k), double(n), each)};
}

double runs_needed(std::size_t k, std::size_t n, double max, double c) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (n == 0 || k > n || !(c > 0.0 && c < 1.0)) return kNaN;
  const double rate = double(k) / double(n);
  if (upper_limit(double(k), double(n), c) <= max) return double(n);
  if (rate >= max) return kInf;
  // The limit at the observed rate falls as the runs grow: double, then bisect.
  const auto above = [&](double m) { return upper_limit(rate * m, m, c) > max; };
  double lo = double(n), hi = double(n);
  if (k == 0) {
    hi = std::max(lo + 1.0, std::ceil(std::log1p(-c) / std::log1p(-max)) + 1.0);  // the closed form, +1 for rounding
  } else {
    while (above(hi)) {
      lo = hi;
      hi *= 2.0;
      if (hi > 1e15) return kInf;
    }
  }
  while (hi - lo > 1.0) {  // above(lo), !above(hi)
    const double mid = std::floor(0.5 * (lo + hi));
    (above(mid) ? lo : hi) = mid;
  }
  return hi;
}

std::string rate_text(std::size_t k, std::size_t n, double confidence) {
  if (n == 0) return "no runs";
  const Interval ci = failure_interval(k, n, confidence);
  return format_number(double(k) / double(n)) + " [" + format_number(ci.lower) + ", " + format_number(ci.upper) + "]";
}

std::string Statistic::text() const {
  switch (kind) {
    case Kind::mean: return "mean";
    case Kind::max: return "max";
    case Kind::min: return "min";
    case Kind::quantile: return "quantile(q=" + format_number(param) + ")";
    case Kind::cvar: return "cvar(alpha=" + format_number(param) + ")";
  }
  return "";
}

double Statistic::operator()(const std::vector<double>& v) const {
  switch (kind) {
    case Kind::mean: return mean(v);
    case Kind::max: return max(v);
    case Kind::min: return min(v);
    case Kind::quantile: return quantile(v, param);
    case Kind::cvar: return cvar(v, param);
  }
  return kNaN;
}

Statistic parse_statistic(const nlohmann::json& obj, const std::string& path, const std::string& source) {
  static const std::vector<std::string> names = {"mean", "max", "min", "quantile", "cvar"};
  const std::string sp = path + ".statistic";
  if (!obj.contains("statistic")) fail(source, sp, "missing: one of mean, max, min, quantile (with q), cvar (with alpha)");
  const auto& s = obj["statistic"];
  if (!s.is_string()) fail(source, sp, "expected a string, got " + s.dump());
  const std::string name = s.get<std::string>();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) {
    const std::string near = nearest_key(name, names);
    fail(source, sp, "unknown statistic " + s.dump() + "; one of mean, max, min, quantile, cvar" +
                         (near.empty() ? std::string() : " (did you mean `" + near + "`?)"));
  }
  Statistic st;
  st.kind = static_cast<Statistic::Kind>(it - names.begin());
  const bool wants_q = st.kind == Statistic::Kind::quantile, wants_alpha = st.kind == Statistic::Kind::cvar;
  if (obj.contains("q") && !wants_q) fail(source, path + ".q", "only `quantile` takes q (the statistic is " + name + ")");
  if (obj.contains("alpha") && !wants_alpha)
    fail(source, path + ".alpha", "only `cvar` takes alpha (the statistic is " + name + ")");
  if (wants_q) {
    if (!obj.contains("q")) fail(source, path + ".q", "missing: `quantile` needs q, 0 ≤ q ≤ 1 (0.5: the median)");
    st.param = number_at(obj, "q", path, source);
    if (st.param < 0.0 || st.param > 1.0) fail(source, path + ".q", "must be in [0, 1], got " + obj["q"].dump());
  }
  if (wants_alpha) {
    if (!obj.contains("alpha"))
      fail(source, path + ".alpha", "missing: `cvar` needs alpha, 0 ≤ alpha < 1 (0.9: the mean of the worst 10%)");
    st.param = number_at(obj, "alpha", path, source);
    if (st.param < 0.0 || st.param >= 1.0)
      fail(source, path + ".alpha", "must be in [0, 1), got " + obj["alpha"].dump());
  }
  return st;
}

std::string Bound::text() const {
  const bool lo = std::isfinite(min), hi = std::isfinite(max);
  if (lo && hi) return "in [" + format_number(min) + ", " + format_number(max) + "]";
  if (hi) return "<= " + format_number(max);
  if (lo) return ">= " + format_number(min);
  return "any";
}

Bound parse_bound(const nlohmann::json& obj, const std::string& path, const std::string& source) {
  Bound b;
  if (!obj.contains("min") && !obj.contains("max")) fail(source, path, "missing a bound: give `max` and/or `min`");
  if (obj.contains("min")) b.min = number_at(obj, "min", path, source);
  if (obj.contains("max")) b.max = number_at(obj, "max", path, source);
  if (b.min > b.max)
    fail(source, path + ".min", "min " + obj["min"].dump() + " is greater than max " + obj["max"].dump());
  return b;
}

}  // namespace slung::stats
