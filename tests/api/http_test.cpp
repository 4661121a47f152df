// The one query-string parser and its one decoding rule ('+' is a space, %XX a byte), the one id
// parser, and that every resource reads its query by them.
#include "api/http.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "api/stream_messages.hpp"

namespace campos::api {
namespace {

using ::testing::ElementsAre;
using ::testing::Optional;

TEST(PercentDecode, PlusIsASpaceAndEscapesAreBytes) {
  EXPECT_THAT(PercentDecode("a+b"), Optional(std::string("a b")));
  EXPECT_THAT(PercentDecode("a%2Bb"), Optional(std::string("a+b")));
  EXPECT_THAT(PercentDecode("%41%7a%2c"), Optional(std::string("Az,")));
  EXPECT_THAT(PercentDecode("%25"), Optional(std::string("%")));
  EXPECT_THAT(PercentDecode(""), Optional(std::string()));
  for (std::string_view bad : {"%", "%4", "a%zz", "%g0", "100%"}) {
    EXPECT_EQ(PercentDecode(bad), std::nullopt) << bad;
  }
}

TEST(SplitQuery, PairsInOrderRawWithoutEmptyOnes) {
  std::vector<QueryParam> params = SplitQuery("a=1&&b=&c&=x&d=e=f&a=2%20");
  std::vector<std::string> shown;
  for (const QueryParam& p : params) {
    shown.push_back(std::string(p.name) + (p.has_value ? "=" : "") + std::string(p.value));
  }
  EXPECT_THAT(shown, ElementsAre("a=1", "b=", "c", "=x", "d=e=f", "a=2%20"));
  EXPECT_TRUE(SplitQuery("").empty());
  EXPECT_TRUE(SplitQuery("&&").empty());
}

TEST(QueryOf, WhatFollowsTheFirstQuestionMarkWithoutAFragment) {
  EXPECT_EQ(QueryOf("/a/b"), "");
  EXPECT_EQ(QueryOf("/a?"), "");
  EXPECT_EQ(QueryOf("/a?x=1&y=2"), "x=1&y=2");
  EXPECT_EQ(QueryOf("/a?x=1?2#frag"), "x=1?2");
}

TEST(TargetToken, TheFirstWellFormedTokenDecoded) {
  EXPECT_EQ(TargetToken("/x"), std::nullopt);
  EXPECT_EQ(TargetToken("/x?tokens=a&token"), std::nullopt);
  EXPECT_THAT(TargetToken("/x?fps=2&token=s3cret"), Optional(std::string("s3cret")));
  EXPECT_THAT(TargetToken("/x?token=%zz&token=a%2Bb"), Optional(std::string("a+b")));
  EXPECT_THAT(TargetToken("/x?token=a+b"), Optional(std::string("a b")));
  EXPECT_THAT(TargetToken("/x?token="), Optional(std::string()));
}

TEST(ParseId, PositiveDecimalIntegersOnly) {
  EXPECT_THAT(ParseId("1"), Optional(std::int64_t{1}));
  EXPECT_THAT(ParseId("9223372036854775807"), Optional(INT64_MAX));
  for (std::string_view bad : {"", "0", "-1", "+1", "1a", " 1", "1.0", "0x10",
                               "9223372036854775808", "99999999999999999999"}) {
    EXPECT_EQ(ParseId(bad), std::nullopt) << bad;
  }
}

// The stream reads its query by the same rule as every other resource: "%2C" is a comma, '+' a
// space (so "1+" is not a camera id).
TEST(StreamQuery, IsDecodedByTheOneRule) {
  engine::Result<StreamFilter> filter = ParseStreamQuery("camera=1%2C3");
  ASSERT_TRUE(filter.ok()) << filter.status().message();
  EXPECT_EQ(filter->cameras, (std::vector<std::int64_t>{1, 3}));
  EXPECT_FALSE(ParseStreamQuery("camera=1+").ok());
  EXPECT_FALSE(ParseStreamQuery("camera=%zz").ok());
}

}  // namespace
}  // namespace campos::api
