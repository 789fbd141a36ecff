#include "forceverify/decision.h"

#include <gtest/gtest.h>

#include <ostream>
#include <string>
#include <vector>

namespace forceverify {
namespace {

// k neighbours of which `positives` are positive (ids 0..k-1, ascending distance).
std::vector<Neighbor> Votes(int k, int positives) {
  std::vector<Neighbor> out;
  for (int i = 0; i < k; ++i) {
    out.push_back(Neighbor{i, static_cast<size_t>(i), 0.01 * i,
                           i < positives ? Label::kPositive : Label::kNegative});
  }
  return out;
}

TEST(Verdict, NamesRoundTrip) {
  for (Verdict v : {Verdict::kNegative, Verdict::kPositive, Verdict::kUncertain}) {
    auto parsed = ParseVerdict(VerdictName(v));
    ASSERT_TRUE(parsed);
    EXPECT_EQ(*parsed, v);
  }
  EXPECT_EQ(VerdictName(Verdict::kUncertain), "uncertain");
  EXPECT_EQ(*ParseVerdict("POSITIVE"), Verdict::kPositive);
  auto bad = ParseVerdict("maybe");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(bad.error().message, "unknown verdict 'maybe' (expected positive, negative or uncertain)");
  // Persisted values.
  EXPECT_EQ(static_cast<int>(Verdict::kNegative), 0);
  EXPECT_EQ(static_cast<int>(Verdict::kPositive), 1);
  EXPECT_EQ(static_cast<int>(Verdict::kUncertain), 2);
}

TEST(CountVotes, KeepsNeighboursAndCounts) {
  const Decision d = CountVotes(Votes(11, 4));
  EXPECT_EQ(d.k, 11);
  EXPECT_EQ(d.positive_votes, 4);
  EXPECT_EQ(d.negative_votes(), 7);
  EXPECT_EQ(d.majority(), Label::kNegative);
  EXPECT_EQ(d.majority_votes(), 7);
  EXPECT_EQ(d.verdict, Verdict::kUncertain);
  ASSERT_EQ(d.neighbors.size(), 11u);
  EXPECT_EQ(d.neighbors[3].id, 3);
  EXPECT_DOUBLE_EQ(d.neighbors[3].distance, 0.03);
}

struct Boundary {
  double l;
  int k;
  int positives;
  Verdict expected;
};

void PrintTo(const Boundary& b, std::ostream* os) {
  *os << "l=" << b.l << " k=" << b.k << " positives=" << b.positives << " -> "
      << VerdictName(b.expected);
}

class LValueBoundary : public ::testing::TestWithParam<Boundary> {};

TEST_P(LValueBoundary, DecidesExactlyAtTheBoundary) {
  const Boundary& b = GetParam();
  const LValueRule rule(b.l);
  const Decision d = rule.Decide(Votes(b.k, b.positives));
  EXPECT_EQ(d.verdict, b.expected) << "l=" << b.l << " k=" << b.k << " positives=" << b.positives;
  EXPECT_EQ(d.positive_votes, b.positives);
  EXPECT_EQ(d.k, b.k);
  EXPECT_EQ(d.reason.empty(), b.expected != Verdict::kUncertain) << d.reason;
}

INSTANTIATE_TEST_SUITE_P(
    K11, LValueBoundary,
    ::testing::Values(
        // l = 90%: 10 of 11 (90.9%) accepted, 9 of 11 (81.8%) not, either class.
        Boundary{90, 11, 10, Verdict::kPositive}, Boundary{90, 11, 9, Verdict::kUncertain},
        Boundary{90, 11, 1, Verdict::kNegative}, Boundary{90, 11, 2, Verdict::kUncertain},
        // l = 100%: unanimity.
        Boundary{100, 11, 11, Verdict::kPositive}, Boundary{100, 11, 10, Verdict::kUncertain},
        Boundary{100, 11, 0, Verdict::kNegative}, Boundary{100, 11, 1, Verdict::kUncertain},
        // l = 100 * 6 / 11 (the authors' grid): 6 of 11 accepted despite rounding.
        Boundary{100.0 * 6 / 11, 11, 6, Verdict::kPositive},
        Boundary{100.0 * 6 / 11, 11, 5, Verdict::kNegative},
        Boundary{100.0 * 7 / 11, 11, 7, Verdict::kPositive},
        Boundary{100.0 * 7 / 11, 11, 6, Verdict::kUncertain},
        Boundary{100.0 * 10 / 11, 11, 10, Verdict::kPositive},
        // (100.0 * 8 / 11) * 11 > 800 in doubles: only the tolerance accepts 8 of 11.
        Boundary{100.0 * 8 / 11, 11, 8, Verdict::kPositive},
        Boundary{100.0 * 8 / 11, 11, 3, Verdict::kNegative},
        Boundary{100.0 * 8 / 11, 11, 7, Verdict::kUncertain},
        Boundary{100.0 * 10 / 11, 11, 9, Verdict::kUncertain},
        // Just above a grid point needs the next vote.
        Boundary{100.0 * 6 / 11 + 1e-6, 11, 6, Verdict::kUncertain},
        // l = 50%: plain majority.
        Boundary{50, 11, 6, Verdict::kPositive}, Boundary{50, 11, 5, Verdict::kNegative},
        Boundary{0, 11, 6, Verdict::kPositive}));

INSTANTIATE_TEST_SUITE_P(
    OtherK, LValueBoundary,
    ::testing::Values(
        // A class tie goes to negative (scikit-learn's smallest label); 5/10 = 50% >= 50.
        Boundary{50, 10, 5, Verdict::kNegative}, Boundary{50.0001, 10, 5, Verdict::kUncertain},
        Boundary{60, 10, 6, Verdict::kPositive}, Boundary{60, 10, 4, Verdict::kNegative},
        Boundary{60, 10, 5, Verdict::kUncertain}, Boundary{100, 4, 4, Verdict::kPositive},
        Boundary{75, 4, 3, Verdict::kPositive}, Boundary{75, 4, 2, Verdict::kUncertain},
        Boundary{100, 1, 1, Verdict::kPositive}, Boundary{100, 1, 0, Verdict::kNegative},
        // Grid points that round above 100 * N_c (see K11's 8/11).
        Boundary{100.0 * 9 / 14, 14, 9, Verdict::kPositive},
        Boundary{100.0 * 18 / 19, 19, 18, Verdict::kPositive},
        Boundary{100.0 * 18 / 19, 19, 17, Verdict::kUncertain}));

TEST(LValueRule, ReasonAndName) {
  const LValueRule rule(100);
  EXPECT_EQ(rule.Name(), "lvalue:100");
  const Decision d = rule.Decide(Votes(11, 9));
  EXPECT_EQ(d.verdict, Verdict::kUncertain);
  EXPECT_EQ(d.reason, "votes 9/11 < l=100%");
  EXPECT_EQ(LValueRule(90).Decide(Votes(11, 2)).reason, "votes 9/11 < l=90%");
  EXPECT_EQ(rule.Fit(NeighborIndex(Metric{}, 1), 11), nullptr);
  const Decision none = rule.Decide({});
  EXPECT_EQ(none.verdict, Verdict::kUncertain);
  EXPECT_EQ(none.reason, "no neighbours");
}

TEST(ParseDecisionRule, LValue) {
  for (const std::string spec : {"lvalue:100", "lvalue:90", "lvalue:54.54545454545455", "lvalue:0"}) {
    auto rule = ParseDecisionRule(spec);
    ASSERT_TRUE(rule) << spec << ": " << rule.error().ToString();
    EXPECT_EQ((*rule)->Name(), spec);
    const auto* lvalue = dynamic_cast<const LValueRule*>(rule->get());
    ASSERT_NE(lvalue, nullptr);
  }
  EXPECT_EQ(dynamic_cast<const LValueRule&>(**ParseDecisionRule("lvalue:90")).l_percent(), 90.0);
}

TEST(ParseDecisionRule, Errors) {
  for (const std::string spec : {"lvalue", "lvalue:", "lvalue:abc", "lvalue:101", "lvalue:-1",
                                 "lvalue:nan", "lvalue:90x"}) {
    auto rule = ParseDecisionRule(spec);
    ASSERT_FALSE(rule) << spec;
    EXPECT_EQ(rule.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(rule.error().message,
              "decision rule '" + spec + "': expected lvalue:L with L a percentage in [0, 100]");
  }
  auto unknown = ParseDecisionRule("vote:3");
  ASSERT_FALSE(unknown);
  // The list of accepted specs grows with the gates; the message starts with the spec.
  EXPECT_TRUE(unknown.error().message.starts_with("unknown decision rule 'vote:3' (expected lvalue:L"))
      << unknown.error().message;
}

}  // namespace
}  // namespace forceverify
