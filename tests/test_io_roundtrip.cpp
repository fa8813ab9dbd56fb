// Results file: writer/reader round trip, params union, determinism of bytes.
#include <slung/io/results.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>

#include <H5Cpp.h>
#include <hdf5_hl.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using slung::RunStatus;
using slung::io::ResultRow;

const double kNaN = std::numeric_limits<double>::quiet_NaN();

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

fs::path tmpdir() {
  fs::path p = fs::temp_directory_path() / ("slung_io_" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p;
}

slung::Trajectory make_trajectory(int run) {
  slung::Trajectory tr;
  for (int k = 0; k < 7; ++k) tr.t.push_back(0.01 * k);
  slung::Series p{"p_uav", "m", "UAV positions", {2, 3}, {}};
  for (int k = 0; k < 7 * 6; ++k) p.data.push_back(run + 0.5 * k);
  slung::Series ten{"tension", "N", "cable tensions", {2}, {}};
  for (int k = 0; k < 14; ++k) ten.data.push_back(k == 3 ? kNaN : 1.0 / (k + 1));
  tr.series = {p, ten};
  return tr;
}

struct Fixture {
  std::vector<ResultRow> rows;
  std::vector<nlohmann::json> params;
  slung::io::WriteInput input;
};

Fixture make_fixture() {
  Fixture f;
  const auto& mc = slung::metric_columns(2);
  const auto& uc = slung::uub_columns();
  const RunStatus st[] = {RunStatus::ok, RunStatus::diverged, RunStatus::ok, RunStatus::timeout, RunStatus::invalid};
  for (int r = 0; r < 5; ++r) {
    ResultRow row;
    row.run = static_cast<std::uint64_t>(2 * r);  // a shard-like subset of runs
    row.seed = 0xfeedbeefcafe0000ull + static_cast<std::uint64_t>(r);
    row.status = st[r];
    row.message = r == 1 ? "diverged: |p| > 1e3 m (é)" : "";
    row.t_fail = r == 1 ? 1.25 : kNaN;
    for (std::size_t k = 0; k < mc.size(); ++k) row.metrics.push_back(k == 2 ? -0.0 : (k == 5 && r == 3) ? kNaN : r + 1e-3 * double(k) / 3.0);
    for (std::size_t k = 0; k < uc.size(); ++k) row.uub.push_back(r * 10.0 + double(k) / 7.0);
    f.rows.push_back(row);
    nlohmann::json user = {{"plant", {{"load", {{"mass", 0.1 + 0.05 * r}}}}}};
    user["obstacles"] = nlohmann::json::array();
    for (int o = 0; o < r % 3; ++o) user["obstacles"].push_back({{"center", {8.0 + o, 7.0, 9.0}}, {"radius", 0.1 * o}});
    f.params.push_back(slung::scenario_to_json(slung::scenario_from_json(user)));
  }
  f.input.info.tool_version = "test";
  f.input.info.spec = "{}";
  f.input.info.spec_hash = "abc";
  f.input.info.spec_name = "roundtrip";
  f.input.info.created = "2026-01-01T00:00:00Z";
  f.input.info.n_uav = 2;
  f.input.info.n_runs_total = 10;
  f.input.info.varied_params = {"plant.load.mass"};
  f.input.info.shard = "1/2";
  f.input.columns = {mc, uc};
  return f;
}

void bind(Fixture& f) {
  f.input.rows = &f.rows;
  f.input.params = [&f](std::size_t i) { return f.params.at(i); };
  f.input.trajectory_runs = {2, 6};
  f.input.load_trajectory = [](std::uint64_t run) { return make_trajectory(static_cast<int>(run)); };
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(IoRoundTrip, RowsTrajectoriesAndAttributesComeBackExactly) {
  Fixture f = make_fixture();
  bind(f);
  const fs::path file = tmpdir() / "rt.h5";
  slung::io::write_results_file(file.string(), f.input);
  EXPECT_FALSE(fs::exists(file.string() + ".tmp"));

  const slung::io::ResultsReader rd(file.string());
  EXPECT_EQ(rd.info().n_runs, 5u);
  EXPECT_EQ(rd.info().n_runs_total, 10u);
  EXPECT_EQ(rd.info().n_ok, 2u);
  EXPECT_EQ(rd.info().n_failed, 3u);
  EXPECT_EQ(rd.info().shard, "1/2");
  EXPECT_EQ(rd.info().spec_name, "roundtrip");
  EXPECT_EQ(rd.info().varied_params, std::vector<std::string>{"plant.load.mass"});
  ASSERT_EQ(rd.columns().metrics.size(), f.input.columns.metrics.size());
  EXPECT_EQ(rd.columns().metrics[0].name, f.input.columns.metrics[0].name);
  EXPECT_EQ(rd.columns().metrics[0].unit, f.input.columns.metrics[0].unit);

  const auto rows = rd.rows();
  ASSERT_EQ(rows.size(), f.rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    EXPECT_EQ(rows[r].run, f.rows[r].run);
    EXPECT_EQ(rows[r].seed, f.rows[r].seed);
    EXPECT_EQ(rows[r].status, f.rows[r].status);
    EXPECT_EQ(rows[r].message, f.rows[r].message);
    EXPECT_TRUE(same_bits(rows[r].t_fail, f.rows[r].t_fail));
    for (std::size_t k = 0; k < rows[r].metrics.size(); ++k)
      EXPECT_TRUE(same_bits(rows[r].metrics[k], f.rows[r].metrics[k])) << r << " " << k;
    for (std::size_t k = 0; k < rows[r].uub.size(); ++k) EXPECT_TRUE(same_bits(rows[r].uub[k], f.rows[r].uub[k]));
  }

  EXPECT_EQ(rd.trajectory_runs(), (std::vector<std::uint64_t>{2, 6}));
  const slung::Trajectory tr = rd.trajectory(6), want = make_trajectory(6);
  EXPECT_EQ(tr.t, want.t);
  ASSERT_EQ(tr.series.size(), want.series.size());
  for (std::size_t s = 0; s < tr.series.size(); ++s) {
    EXPECT_EQ(tr.series[s].name, want.series[s].name);
    EXPECT_EQ(tr.series[s].unit, want.series[s].unit);
    EXPECT_EQ(tr.series[s].inner_shape, want.series[s].inner_shape);
    ASSERT_EQ(tr.series[s].data.size(), want.series[s].data.size());
    for (std::size_t k = 0; k < tr.series[s].data.size(); ++k)
      EXPECT_TRUE(same_bits(tr.series[s].data[k], want.series[s].data[k]));
  }
  EXPECT_THROW(rd.trajectory(4), slung::InputError);

  // /params: every leaf, and the union over runs (obstacle counts 0, 1, 2).
  const auto mass = rd.numeric_column("/params/plant.load.mass");
  ASSERT_EQ(mass.size(), 5u);
  for (int r = 0; r < 5; ++r) EXPECT_DOUBLE_EQ(mass[r], 0.1 + 0.05 * r);
  EXPECT_EQ(rd.shape("/params/obstacles.1.center"), (std::vector<std::size_t>{5, 3}));
  const auto c1 = rd.numeric_column("/params/obstacles.1.center");
  EXPECT_TRUE(std::isnan(c1[0]) && std::isnan(c1[3 * 1]) && std::isnan(c1[3 * 3]));  // rows 0, 1, 3: < 2 obstacles
  EXPECT_DOUBLE_EQ(c1[3 * 2], 9.0);                                                   // row 2 has two
  EXPECT_EQ(rd.shape("/params/plant.load.cable_length"), (std::vector<std::size_t>{5, 2}));
  const auto names = rd.param_names();
  EXPECT_TRUE(std::binary_search(names.begin(), names.end(), "n_uav"));
  EXPECT_TRUE(std::binary_search(names.begin(), names.end(), "integration.stepper"));
}

TEST(IoRoundTrip, LayoutHasScaleEnumUnitsAndChunks) {
  Fixture f = make_fixture();
  bind(f);
  const fs::path file = tmpdir() / "layout.h5";
  slung::io::write_results_file(file.string(), f.input);
  H5::H5File h(file.string(), H5F_ACC_RDONLY);
  H5::DataSet run = h.openDataSet("run");
  EXPECT_GT(H5DSis_scale(run.getId()), 0);
  const std::string m0 = "metrics/" + f.input.columns.metrics[0].name;
  for (const std::string& name : {m0, std::string("status"), std::string("params/plant.load.mass"),
                                  std::string("uub/B_s"), std::string("seed"), std::string("status_message")}) {
    H5::DataSet ds = h.openDataSet(name);
    EXPECT_GT(H5DSis_attached(ds.getId(), run.getId(), 0), 0) << name;
    H5::DSetCreatPropList p = ds.getCreatePlist();
    EXPECT_EQ(p.getLayout(), H5D_CHUNKED) << name;
    EXPECT_TRUE(ds.attrExists("units")) << name;
    EXPECT_TRUE(ds.attrExists("description")) << name;
  }
  H5::DataSet st = h.openDataSet("status");
  ASSERT_EQ(st.getTypeClass(), H5T_ENUM);
  H5::EnumType et = st.getEnumType();
  EXPECT_EQ(et.getNmembers(), static_cast<int>(slung::all_statuses().size()));
  std::int8_t v = static_cast<std::int8_t>(RunStatus::cable_overstretched);
  EXPECT_EQ(et.nameOf(&v, 64), "cable_overstretched");
  H5::DataSet wall = h.openDataSet("metrics/wall_seconds");
  EXPECT_TRUE(wall.attrExists("nondeterministic"));
  EXPECT_FALSE(h.openDataSet(m0).attrExists("nondeterministic"));
}

TEST(IoRoundTrip, EqualInputsGiveEqualBytesAndContentsIgnoreCreated) {
  Fixture f = make_fixture();
  bind(f);
  const fs::path a = tmpdir() / "a.h5", b = tmpdir() / "b.h5", c = tmpdir() / "c.h5";
  slung::io::write_results_file(a.string(), f.input);
  slung::io::write_results_file(b.string(), f.input);
  EXPECT_EQ(slurp(a), slurp(b)) << "no object time stamps: equal inputs must give equal bytes";

  f.input.info.created = "2030-05-05T05:05:05Z";
  f.input.info.threads = 7;
  const std::size_t wall = [&] {
    for (std::size_t k = 0; k < f.input.columns.metrics.size(); ++k)
      if (f.input.columns.metrics[k].name == "wall_seconds") return k;
    return std::size_t(0);
  }();
  f.rows[1].metrics[wall] = 123.0;  // nondeterministic column: ignored
  slung::io::write_results_file(c.string(), f.input);
  EXPECT_EQ(slung::io::dataset_contents(a.string()), slung::io::dataset_contents(c.string()));
  EXPECT_NE(slung::io::dataset_contents(a.string(), false), slung::io::dataset_contents(c.string(), false));

  // created and threads are listed as nondeterministic: the attributes still compare equal.
  EXPECT_EQ(slung::io::attribute_contents(a.string()), slung::io::attribute_contents(c.string()));

  f.rows[4].uub[3] = std::nextafter(f.rows[4].uub[3], 1e9);  // one ulp in one cell must show
  slung::io::write_results_file(c.string(), f.input);
  EXPECT_NE(slung::io::dataset_contents(a.string()), slung::io::dataset_contents(c.string()));
}

TEST(IoRoundTrip, AttributeContentsSeeAChangedUnit) {
  Fixture f = make_fixture();
  bind(f);
  const fs::path a = tmpdir() / "attr_a.h5", c = tmpdir() / "attr_c.h5";
  slung::io::write_results_file(a.string(), f.input);
  f.input.columns.metrics[0].unit = "kg";  // the datasets are the same; one attribute is not
  slung::io::write_results_file(c.string(), f.input);
  EXPECT_EQ(slung::io::dataset_contents(a.string()), slung::io::dataset_contents(c.string()));
  const auto before = slung::io::attribute_contents(a.string()), after = slung::io::attribute_contents(c.string());
  ASSERT_NE(before, after);
  const std::string key = "/metrics/" + f.input.columns.metrics[0].name + "@units";
  ASSERT_TRUE(before.count(key)) << key;
  EXPECT_NE(after.at(key).find("kg"), std::string::npos) << after.at(key);
}

TEST(IoRoundTrip, RejectsNonResultsFiles) {
  const fs::path p = tmpdir() / "not.h5";
  std::ofstream(p) << "hello";
  EXPECT_THROW(slung::io::ResultsReader(p.string()), slung::InputError);
  EXPECT_THROW(slung::io::ResultsReader((tmpdir() / "missing.h5").string()), slung::InputError);
}

TEST(IoRoundTrip, FlattenNamesArraysOfObjectsAndArraysByIndex) {
  const nlohmann::json j = {{"a", {{"b", 1}, {"v", {1.0, 2.0}}}},
                            {"obstacles", {{{"center", {1, 2, 3}}}, {{"center", {4, 5, 6}}}}},
                            {"offsets", {{0, 0, 0}, {1, 0, 0}}},
                            {"empty", nlohmann::json::array()},
                            {"s", "x"}};
  std::map<std::string, nlohmann::json> m;
  for (auto& [k, v] : slung::io::flatten_params(j)) m[k] = v;
  EXPECT_EQ(m.size(), 7u);
  EXPECT_EQ(m.at("a.b"), 1);
  EXPECT_EQ(m.at("a.v"), nlohmann::json({1.0, 2.0}));
  EXPECT_EQ(m.at("obstacles.1.center"), nlohmann::json({4, 5, 6}));
  EXPECT_EQ(m.at("offsets.1"), nlohmann::json({1, 0, 0}));
  EXPECT_EQ(m.count("empty"), 0u);
}

}  // namespace
