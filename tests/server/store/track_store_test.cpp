// The TrackRepository contract, checked on every implementation: the SQLite store (filled through
// the real TrackWriter) and the in-memory one the API tests rely on.
#include "server/store/track_store.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>

#include "server/store/track_writer.hpp"
#include "tests/server/store/migrated_database.hpp"
#include "tests/support/memory_track_repository.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server::store {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

api::TrackSample Sample(std::int64_t t, double x, double y, std::vector<std::int64_t> cameras,
                        std::optional<double> height = 1.7) {
  api::TrackSample s;
  s.time_ms = t;
  s.x_m = x;
  s.y_m = y;
  s.cov_xx = 0.04;
  s.cov_xy = -0.01;
  s.cov_yy = 0.09;
  s.height_m = height;
  s.cameras = std::move(cameras);
  return s;
}

// A query built field by field (designated initialisers would leave members unnamed).
struct Q {
  Q& From(std::int64_t v) {
    q.from_ms = v;
    return *this;
  }
  Q& To(std::int64_t v) {
    q.to_ms = v;
    return *this;
  }
  Q& Box(double a, double b, double c, double d) {
    q.bbox = std::array<double, 4>{a, b, c, d};
    return *this;
  }
  Q& Camera(std::int64_t v) {
    q.camera = v;
    return *this;
  }
  Q& Classes(api::ClassFilter v) {
    q.classes = std::move(v);
    return *this;
  }
  Q& Limit(int v) {
    q.limit = v;
    return *this;
  }
  Q& Cursor(std::string v) {
    q.cursor = std::move(v);
    return *this;
  }
  operator api::TrackQuery() const { return q; }  // NOLINT: implicit by design
  api::TrackQuery q;
};

class TrackStoreFixture {
 public:
  virtual ~TrackStoreFixture() = default;
  // Every point of the track has the class `cls`.
  virtual void Add(std::int64_t id, std::vector<api::TrackSample> points,
                   std::optional<std::int64_t> end_ms,
                   engine::ObjectClass cls = engine::ObjectClass::kUnknown) = 0;
  virtual api::TrackRepository* repo() = 0;
};

class MemoryTrackStoreFixture : public TrackStoreFixture {
 public:
  void Add(std::int64_t id, std::vector<api::TrackSample> points,
           std::optional<std::int64_t> end_ms,
           engine::ObjectClass cls = engine::ObjectClass::kUnknown) override {
    repo_.Add(id, std::move(points), end_ms, cls);
  }
  api::TrackRepository* repo() override { return &repo_; }

 private:
  testing::MemoryTrackRepository repo_;
};

class SqliteTrackStoreFixture : public TrackStoreFixture {
 public:
  SqliteTrackStoreFixture() {
    TrackWriterOptions options;
    options.retention_days = 0;
    auto writer = TrackWriter::Open(dir_.File("tracks.db"), options, nullptr);
    EXPECT_TRUE(writer.ok()) << writer.status().message();
    writer_ = std::move(writer).value();
    store_ = std::make_unique<SqliteTrackStore>(db_->db.get(), &db_->mutex);
  }
  void Add(std::int64_t id, std::vector<api::TrackSample> points,
           std::optional<std::int64_t> end_ms,
           engine::ObjectClass cls = engine::ObjectClass::kUnknown) override {
    std::vector<TrackPoint> out;
    for (const api::TrackSample& s : points) {
      out.push_back({id, s.time_ms, s.x_m, s.y_m, s.cov_xx, s.cov_xy, s.cov_yy,
                     s.height_m.value_or(std::nan("")), s.cameras, cls});
    }
    std::vector<TrackEnd> ends;
    if (end_ms) ends.push_back({id, *end_ms});
    writer_->Submit(std::move(out), std::move(ends));
    writer_->Flush();
    EXPECT_EQ(writer_->Stats().last_error, "");
  }
  api::TrackRepository* repo() override { return store_.get(); }

 private:
  testing::TempDir dir_;
  std::unique_ptr<MigratedDatabase> db_ = OpenMigrated(dir_.File("tracks.db"));
  std::unique_ptr<TrackWriter> writer_;
  std::unique_ptr<SqliteTrackStore> store_;
};

struct TrackStoreFactory {
  std::string name;
  std::function<std::unique_ptr<TrackStoreFixture>()> make;
};
void PrintTo(const TrackStoreFactory& f, std::ostream* os) { *os << f.name; }

class TrackRepositoryContract : public ::testing::TestWithParam<TrackStoreFactory> {
 protected:
  // Three tracks:
  //   1: t 1000..5000 along y = 0, x = 0..4, camera 1, ended at 5500, a person
  //   2: t 3000..9000 along x = 10, y = 10..16, cameras 2 and 3, live, height unknown, a car
  //   3: t 20000..21000 at (-5, -5), cameras 1 and 3, live, class unknown
  void SetUp() override {
    fixture_ = GetParam().make();
    std::vector<api::TrackSample> one, two;
    for (int i = 0; i < 5; ++i) one.push_back(Sample(1000 + 1000 * i, i, 0, {1}));
    for (int i = 0; i < 7; ++i) {
      two.push_back(Sample(3000 + 1000 * i, 10, 10 + i, {i % 2 == 0 ? 2 : 3}, std::nullopt));
    }
    fixture_->Add(1, one, 5500, engine::ObjectClass::kPerson);
    fixture_->Add(2, two, std::nullopt, engine::ObjectClass::kCar);
    fixture_->Add(3, {Sample(20000, -5, -5, {1, 3}), Sample(21000, -5, -5, {3})}, std::nullopt);
  }
  api::TrackRepository& repo() { return *fixture_->repo(); }

  std::vector<std::int64_t> Ids(const api::TrackQuery& query) {
    auto page = repo().List(query);
    EXPECT_TRUE(page.ok()) << page.status().message();
    std::vector<std::int64_t> ids;
    if (page.ok()) {
      for (const auto& t : page->tracks) ids.push_back(t.id);
    }
    return ids;
  }

  std::unique_ptr<TrackStoreFixture> fixture_;
};

TEST_P(TrackRepositoryContract, ListsEveryTrackWithItsSummary) {
  auto page = repo().List({});
  ASSERT_TRUE(page.ok()) << page.status().message();
  ASSERT_EQ(page->tracks.size(), 3u);
  EXPECT_FALSE(page->next_cursor.has_value());
  const api::TrackSummary& one = page->tracks[0];
  EXPECT_EQ(one.id, 1);
  EXPECT_EQ(one.start_ms, 1000);
  EXPECT_EQ(one.last_ms, 5000);
  EXPECT_EQ(one.end_ms, std::optional<std::int64_t>(5500));
  EXPECT_EQ(one.points, 5);
  EXPECT_THAT(one.cameras, ElementsAre(1));
  EXPECT_THAT(one.bbox, ElementsAre(0, 0, 4, 0));
  const api::TrackSummary& two = page->tracks[1];
  EXPECT_FALSE(two.end_ms.has_value());
  EXPECT_EQ(two.points, 7);
  EXPECT_THAT(two.cameras, ElementsAre(2, 3));
  EXPECT_THAT(two.bbox, ElementsAre(10, 10, 10, 16));
  EXPECT_THAT(page->tracks[2].cameras, ElementsAre(1, 3));
  EXPECT_EQ(one.cls, engine::ObjectClass::kPerson);
  EXPECT_EQ(two.cls, engine::ObjectClass::kCar);
  EXPECT_EQ(page->tracks[2].cls, engine::ObjectClass::kUnknown);
  // One track's summary carries it too.
  auto detail = repo().Get(2, std::nullopt, std::nullopt, 10);
  ASSERT_TRUE(detail.ok());
  EXPECT_EQ(detail->track.cls, engine::ObjectClass::kCar);
}

TEST_P(TrackRepositoryContract, ClassesSelectTracksOfThoseClasses) {
  using engine::ObjectClass;
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kPerson})), ElementsAre(1));
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kUnknown})), ElementsAre(3));
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kUnknown, ObjectClass::kPerson})), ElementsAre(1, 3));
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kPerson, ObjectClass::kCar, ObjectClass::kTruck})),
              ElementsAre(1, 2));
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kBus})), IsEmpty());
  // With the other filters, and across pages.
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kCar}).Camera(3)), ElementsAre(2));
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kCar}).Camera(1)), IsEmpty());
  EXPECT_THAT(Ids(Q().Classes({ObjectClass::kPerson}).From(6000)), IsEmpty());
  auto first = repo().List(Q().Classes({ObjectClass::kUnknown, ObjectClass::kPerson}).Limit(1));
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE(first->next_cursor.has_value());
  EXPECT_THAT(
      Ids(Q().Classes({ObjectClass::kUnknown, ObjectClass::kPerson}).Cursor(*first->next_cursor)),
      ElementsAre(3));
  // The bulk points select the same tracks and say their class.
  api::PointsQuery points;
  points.from_ms = 0;
  points.to_ms = 30000;
  points.classes = api::ClassFilter{ObjectClass::kUnknown, ObjectClass::kCar};
  auto page = repo().Points(points);
  ASSERT_TRUE(page.ok()) << page.status().message();
  ASSERT_EQ(page->tracks.size(), 2u);
  EXPECT_EQ(page->tracks[0].track.id, 2);
  EXPECT_EQ(page->tracks[0].track.cls, ObjectClass::kCar);
  EXPECT_EQ(page->tracks[1].track.id, 3);
  EXPECT_EQ(page->tracks[1].track.cls, ObjectClass::kUnknown);
  // A filter that is not one: empty, out of order or repeated.
  for (api::ClassFilter bad :
       {api::ClassFilter{}, api::ClassFilter{ObjectClass::kCar, ObjectClass::kPerson},
        api::ClassFilter{ObjectClass::kCar, ObjectClass::kCar}}) {
    EXPECT_EQ(repo().List(Q().Classes(bad)).status().code(), engine::StatusCode::kInvalidArgument);
    points.classes = bad;
    EXPECT_EQ(repo().Points(points).status().code(), engine::StatusCode::kInvalidArgument);
  }
}

TEST_P(TrackRepositoryContract, TimeWindowSelectsOverlappingTracks) {
  EXPECT_THAT(Ids(Q().From(6000).To(10000)), ElementsAre(2));
  EXPECT_THAT(Ids(Q().From(0).To(999)), IsEmpty());
  EXPECT_THAT(Ids(Q().To(3000)), ElementsAre(1, 2));
  EXPECT_THAT(Ids(Q().From(9001)), ElementsAre(3));
  // Track 1 ended at 5500, after its last point: its span reaches 5500.
  EXPECT_THAT(Ids(Q().From(5400).To(5600)), ElementsAre(1, 2));
  // Edges are included.
  EXPECT_THAT(Ids(Q().From(21000).To(21000)), ElementsAre(3));
}

TEST_P(TrackRepositoryContract, BoxNeedsAPointInsideNotJustAnOverlappingBox) {
  EXPECT_THAT(Ids(Q().Box(9, 9, 11, 11)), ElementsAre(2));
  EXPECT_THAT(Ids(Q().Box(-6, -6, 0, 0)), ElementsAre(1, 3));
  // Inside track 1's box but between its points (x = 1 and x = 2).
  EXPECT_THAT(Ids(Q().Box(1.2, -1, 1.8, 1)), IsEmpty());
  // With a window, the point must be in the window too: (0,0) and (1,0) are at 1000 and 2000.
  EXPECT_THAT(Ids(Q().From(3000).Box(0, -1, 1, 1)), IsEmpty());
  EXPECT_THAT(Ids(Q().From(2000).Box(0, -1, 1, 1)), ElementsAre(1));
}

TEST_P(TrackRepositoryContract, CameraSelectsTracksItSaw) {
  EXPECT_THAT(Ids(Q().Camera(3)), ElementsAre(2, 3));
  EXPECT_THAT(Ids(Q().Camera(1)), ElementsAre(1, 3));
  EXPECT_THAT(Ids(Q().Camera(9)), IsEmpty());
}

TEST_P(TrackRepositoryContract, PagesFollowCursorsToTheEnd) {
  api::TrackQuery query = Q().Limit(2);
  auto first = repo().List(query);
  ASSERT_TRUE(first.ok());
  ASSERT_EQ(first->tracks.size(), 2u);
  ASSERT_TRUE(first->next_cursor.has_value());
  query.cursor = first->next_cursor;
  auto second = repo().List(query);
  ASSERT_TRUE(second.ok());
  ASSERT_EQ(second->tracks.size(), 1u);
  EXPECT_EQ(second->tracks[0].id, 3);
  EXPECT_FALSE(second->next_cursor.has_value());

  // Filters and cursors combine.
  api::TrackQuery filtered = Q().Camera(3).Limit(1);
  auto a = repo().List(filtered);
  ASSERT_TRUE(a.ok() && a->next_cursor);
  EXPECT_EQ(a->tracks[0].id, 2);
  filtered.cursor = a->next_cursor;
  auto b = repo().List(filtered);
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(b->tracks.size(), 1u);
  EXPECT_EQ(b->tracks[0].id, 3);
  EXPECT_FALSE(b->next_cursor.has_value());
}

TEST_P(TrackRepositoryContract, RefusesInvalidQueries) {
  auto zero = repo().List(Q().Limit(0));
  EXPECT_EQ(zero.status().code(), engine::StatusCode::kInvalidArgument);
  auto big = repo().List(Q().Limit(api::kMaxTrackPageSize + 1));
  EXPECT_EQ(big.status().code(), engine::StatusCode::kInvalidArgument);
  auto cursor = repo().List(Q().Cursor("nonsense"));
  EXPECT_EQ(cursor.status().code(), engine::StatusCode::kInvalidArgument);
  auto window = repo().List(Q().From(10).To(5));
  EXPECT_EQ(window.status().code(), engine::StatusCode::kInvalidArgument);
}

TEST_P(TrackRepositoryContract, GetReturnsPointsInTimeOrder) {
  auto two = repo().Get(2, std::nullopt, std::nullopt, 1000);
  ASSERT_TRUE(two.ok()) << two.status().message();
  EXPECT_EQ(two->track.id, 2);
  EXPECT_FALSE(two->truncated);
  ASSERT_EQ(two->points.size(), 7u);
  for (std::size_t i = 0; i < two->points.size(); ++i) {
    const api::TrackSample& p = two->points[i];
    EXPECT_EQ(p.time_ms, 3000 + 1000 * static_cast<std::int64_t>(i));
    EXPECT_DOUBLE_EQ(p.x_m, 10);
    EXPECT_DOUBLE_EQ(p.y_m, 10 + static_cast<double>(i));
    EXPECT_DOUBLE_EQ(p.cov_xx, 0.04);
    EXPECT_DOUBLE_EQ(p.cov_xy, -0.01);
    EXPECT_DOUBLE_EQ(p.cov_yy, 0.09);
    EXPECT_FALSE(p.height_m.has_value());
    EXPECT_THAT(p.cameras, ElementsAre(i % 2 == 0 ? 2 : 3));
  }
  auto one = repo().Get(1, std::nullopt, std::nullopt, 1000);
  ASSERT_TRUE(one.ok());
  ASSERT_FALSE(one->points.empty());
  EXPECT_EQ(one->points[0].height_m, std::optional<double>(1.7));
  auto three = repo().Get(3, std::nullopt, std::nullopt, 1000);
  ASSERT_TRUE(three.ok());
  EXPECT_THAT(three->points[0].cameras, ElementsAre(1, 3));
}

TEST_P(TrackRepositoryContract, GetHonoursWindowAndMaxPoints) {
  auto window = repo().Get(2, 4000, 6000, 1000);
  ASSERT_TRUE(window.ok());
  ASSERT_EQ(window->points.size(), 3u);
  EXPECT_EQ(window->points.front().time_ms, 4000);
  EXPECT_EQ(window->points.back().time_ms, 6000);
  auto capped = repo().Get(2, std::nullopt, std::nullopt, 2);
  ASSERT_TRUE(capped.ok());
  EXPECT_TRUE(capped->truncated);
  ASSERT_EQ(capped->points.size(), 2u);
  EXPECT_EQ(capped->points[1].time_ms, 4000);
  auto exact = repo().Get(3, std::nullopt, std::nullopt, 2);
  ASSERT_TRUE(exact.ok());
  EXPECT_FALSE(exact->truncated);
}

TEST_P(TrackRepositoryContract, UnknownTrackIsNotFound) {
  auto missing = repo().Get(99, std::nullopt, std::nullopt, 10);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), engine::StatusCode::kNotFound);
  EXPECT_EQ(missing.status().message(), "no track with id 99");
}

// A points query built field by field.
api::PointsQuery PQ(std::int64_t from, std::int64_t to, std::int64_t step, int limit = 1000) {
  api::PointsQuery q;
  q.from_ms = from;
  q.to_ms = to;
  q.step_ms = step;
  q.limit = limit;
  return q;
}

// (track id, time) of every point of every page, following the cursors; the pages' sizes too.
struct Walk {
  std::vector<std::pair<std::int64_t, std::int64_t>> points;
  std::vector<std::int64_t> page_sizes;
};
Walk WalkPages(api::TrackRepository& repo, api::PointsQuery query) {
  Walk walk;
  for (int guard = 0; guard < 10000; ++guard) {
    auto page = repo.Points(query);
    EXPECT_TRUE(page.ok()) << page.status().message();
    if (!page.ok()) break;
    std::int64_t n = 0;
    for (const api::TrackPoints& tp : page->tracks) {
      EXPECT_FALSE(tp.points.empty());
      for (const api::TrackSample& p : tp.points) walk.points.emplace_back(tp.track.id, p.time_ms);
      n += static_cast<std::int64_t>(tp.points.size());
    }
    EXPECT_EQ(n, page->points);
    walk.page_sizes.push_back(n);
    if (!page->next_cursor) break;
    EXPECT_EQ(n, query.limit) << "a page before the last is full";
    query.cursor = page->next_cursor;
  }
  return walk;
}

using Points = std::vector<std::pair<std::int64_t, std::int64_t>>;

TEST_P(TrackRepositoryContract, PointsOfEveryTrackInTheWindow) {
  auto page = repo().Points(PQ(0, 30000, 0));
  ASSERT_TRUE(page.ok()) << page.status().message();
  EXPECT_FALSE(page->next_cursor.has_value());
  ASSERT_EQ(page->tracks.size(), 3u);
  EXPECT_EQ(page->points, 14);
  EXPECT_EQ(page->tracks[0].track.id, 1);
  EXPECT_EQ(page->tracks[0].track.end_ms, std::optional<std::int64_t>(5500));
  EXPECT_THAT(page->tracks[1].track.cameras, ElementsAre(2, 3));
  const api::TrackSample& p = page->tracks[1].points[2];
  EXPECT_EQ(p.time_ms, 5000);
  EXPECT_DOUBLE_EQ(p.x_m, 10);
  EXPECT_DOUBLE_EQ(p.y_m, 12);
  EXPECT_DOUBLE_EQ(p.cov_yy, 0.09);
  EXPECT_THAT(p.cameras, ElementsAre(2));

  // The window cuts the tracks' points; a track with no point in it is left out.
  EXPECT_EQ(WalkPages(repo(), PQ(4000, 6000, 0)).points,
            (Points{{1, 4000}, {1, 5000}, {2, 4000}, {2, 5000}, {2, 6000}}));
  EXPECT_EQ(WalkPages(repo(), PQ(5400, 5600, 0)).points, Points{});
}

TEST_P(TrackRepositoryContract, PointsKeepTheFirstOfEachBucketAndTheLast) {
  // Buckets of 2500 ms from 0. Track 1 (1000..5000): buckets 0,0,1,1,2 -> 1000, 3000, 5000.
  // Track 2 (3000..9000): 1,1,2,2,2,3,3 -> 3000, 5000, 8000, and 9000, its last.
  // Track 3 (20000, 21000): one bucket -> both, the second as its last.
  EXPECT_EQ(WalkPages(repo(), PQ(0, 30000, 2500)).points, (Points{{1, 1000},
                                                                  {1, 3000},
                                                                  {1, 5000},
                                                                  {2, 3000},
                                                                  {2, 5000},
                                                                  {2, 8000},
                                                                  {2, 9000},
                                                                  {3, 20000},
                                                                  {3, 21000}}));
  // A step longer than the window: each track's first and last point in it.
  EXPECT_EQ(WalkPages(repo(), PQ(2000, 8000, 1'000'000)).points,
            (Points{{1, 2000}, {1, 5000}, {2, 3000}, {2, 8000}}));
}

TEST_P(TrackRepositoryContract, PointsFiltersSelectTracksAsTheListDoes) {
  // The box selects track 2 and brings all its points in the window, y = 16 too.
  api::PointsQuery boxed = PQ(0, 30000, 0);
  boxed.bbox = std::array<double, 4>{9, 9, 11, 11};
  Walk box = WalkPages(repo(), boxed);
  ASSERT_EQ(box.points.size(), 7u);
  EXPECT_EQ(box.points.front(), std::make_pair(std::int64_t{2}, std::int64_t{3000}));
  api::PointsQuery camera = PQ(0, 30000, 0);
  camera.camera = 1;
  Walk by_camera = WalkPages(repo(), camera);
  std::set<std::int64_t> ids;
  for (const auto& [id, t] : by_camera.points) ids.insert(id);
  EXPECT_THAT(ids, ElementsAre(1, 3));
}

TEST_P(TrackRepositoryContract, PointsPagesJoinToTheWholeAnswer) {
  for (std::int64_t step : {0, 1, 2500, 3000, 1'000'000}) {
    Points whole = WalkPages(repo(), PQ(1500, 25000, step, 1000)).points;
    ASSERT_FALSE(whole.empty());
    for (int limit = 1; limit <= 15; ++limit) {
      Walk paged = WalkPages(repo(), PQ(1500, 25000, step, limit));
      EXPECT_EQ(paged.points, whole) << "step " << step << " limit " << limit;
    }
  }
}

TEST_P(TrackRepositoryContract, PointsRefuseInvalidQueries) {
  EXPECT_EQ(repo().Points(PQ(0, 10, 0, 0)).status().code(), engine::StatusCode::kInvalidArgument);
  EXPECT_EQ(repo().Points(PQ(0, 10, 0, api::kMaxPointsPageSize + 1)).status().code(),
            engine::StatusCode::kInvalidArgument);
  EXPECT_EQ(repo().Points(PQ(0, 10, -1)).status().code(), engine::StatusCode::kInvalidArgument);
  EXPECT_EQ(repo().Points(PQ(10, 5, 0)).status().code(), engine::StatusCode::kInvalidArgument);
  api::PointsQuery cursor = PQ(0, 10, 0);
  cursor.cursor = "t1";
  EXPECT_EQ(repo().Points(cursor).status().code(), engine::StatusCode::kInvalidArgument);
}

// A dense track (100 Hz for 20 s, with a gap), where the SQLite store seeks bucket by bucket,
// against the in-memory store's plain reading, over many steps, windows and page sizes.
TEST(TrackPointsTest, SqliteSeeksGiveWhatTheReferenceReads) {
  MemoryTrackStoreFixture memory;
  SqliteTrackStoreFixture sqlite;
  std::vector<api::TrackSample> dense, sparse;
  for (std::int64_t t = 100'000; t < 120'000; t += 10) {
    if (t >= 105'000 && t < 107'500) continue;  // unseen for 2.5 s
    dense.push_back(Sample(t, 0.001 * static_cast<double>(t % 7000), 1, {1}));
  }
  for (std::int64_t t = 99'000; t < 125'000; t += 1000) sparse.push_back(Sample(t, 5, 5, {2}));
  for (TrackStoreFixture* f :
       {static_cast<TrackStoreFixture*>(&memory), static_cast<TrackStoreFixture*>(&sqlite)}) {
    f->Add(7, dense, 120'500);
    f->Add(8, sparse, std::nullopt);
  }
  for (std::int64_t step : {0, 7, 100, 333, 1000, 2500, 60'000}) {
    for (auto [from, to] : {std::pair<std::int64_t, std::int64_t>{0, 200'000},
                            {100'005, 119'995},
                            {104'999, 107'501}}) {
      for (int limit : {1, 3, 50, 100000}) {
        if (step == 0 && limit < 50) continue;  // (thousands of pages: slow, adds nothing)
        Walk want = WalkPages(*memory.repo(), PQ(from, to, step, limit));
        Walk got = WalkPages(*sqlite.repo(), PQ(from, to, step, limit));
        EXPECT_EQ(got.points, want.points)
            << "step " << step << " window " << from << ".." << to << " limit " << limit;
      }
    }
  }
  // 100 Hz with 1 s steps: one point a second plus the last, not the 1750 stored.
  Walk second = WalkPages(*sqlite.repo(), PQ(100'000, 120'000, 1000, 100000));
  std::size_t dense_points = 0;
  for (const auto& [id, t] : second.points) dense_points += id == 7 ? 1 : 0;
  EXPECT_EQ(dense_points, 20u - 2u + 1u);  // 20 buckets, 2 in the gap (105, 106 s), and the last
}

INSTANTIATE_TEST_SUITE_P(
    All, TrackRepositoryContract,
    ::testing::Values(
        TrackStoreFactory{"Memory", [] { return std::make_unique<MemoryTrackStoreFixture>(); }},
        TrackStoreFactory{"Sqlite", [] { return std::make_unique<SqliteTrackStoreFixture>(); }}),
    [](const auto& param_info) { return param_info.param.name; });

}  // namespace
}  // namespace campos::server::store
