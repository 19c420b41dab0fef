// Time and clock conversion: exact, no drift over long runs.
#include <gtest/gtest.h>

#include "tlm/time.hpp"

using namespace tlm;
using namespace tlm::literals;

TEST(Time, UnitsAndLiterals) {
  EXPECT_EQ(Time::ns(1).value(), 1'000'000u);
  EXPECT_EQ((3_us).value(), 3'000'000'000u);
  EXPECT_EQ(1_ns + 500_ps, Time::ps(1500));
  EXPECT_EQ(Time::ps(1500).str(), "1.5 ns");
  EXPECT_EQ(Time::zero().str(), "0 s");
  EXPECT_EQ(Time::fs(312500).str(), "312.5 ps");
}

TEST(Time, Parse) {
  EXPECT_EQ(parse_time("10 ns"), 10_ns);
  EXPECT_EQ(parse_time("2.5us"), Time::ns(2500));
  EXPECT_EQ(parse_time("7"), Time::fs(7));
  EXPECT_EQ(parse_time("0.000001 ns"), Time::fs(1));
  EXPECT_THROW(parse_time("0.0000001 ns"), std::invalid_argument);
  EXPECT_THROW(parse_time("10 parsecs"), std::invalid_argument);
  EXPECT_THROW(parse_time("ns"), std::invalid_argument);
  EXPECT_THROW(parse_time("99999999999 s"), std::invalid_argument);
}

TEST(Time, ParseScientificNotation) {
  EXPECT_EQ(parse_time("1e3 ns"), Time::us(1));
  EXPECT_EQ(parse_time("2.5E-1 us"), Time::ns(250));
  EXPECT_EQ(parse_time("1e+2 ps"), Time::ps(100));
  EXPECT_EQ(parse_time("1e-6 ns"), Time::fs(1));
  EXPECT_EQ(parse_time("0e99 s"), Time::fs(0));
  EXPECT_THROW(parse_time("1e-7 ns"), std::invalid_argument);   // finer than 1 fs
  EXPECT_THROW(parse_time("1e30 s"), std::invalid_argument);    // too large
  EXPECT_THROW(parse_time("1e99999 s"), std::invalid_argument);
  EXPECT_THROW(parse_time("1e ns"), std::invalid_argument);
  // A long value is not echoed whole.
  try {
    parse_time(std::string(100000, '7') + " parsecs");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_LT(std::string(e.what()).size(), 300u) << e.what();
  }
}

TEST(Clock, ExactPeriodsForProjectClocks) {
  EXPECT_EQ(Clock(3'200'000'000).cycles(1), Time::fs(312'500));
  EXPECT_EQ(Clock(200'000'000).cycles(1), Time::ns(5));
  // 2.4 GHz: 416 666.67 fs per cycle; 3 cycles are exactly 1.25 ns.
  EXPECT_EQ(Clock(2'400'000'000).cycles(3), Time::ps(1250));
  // 148 MHz: 37 cycles take exactly 250 ns.
  EXPECT_EQ(Clock(148'000'000).cycles(37), Time::ns(250));
}

TEST(Clock, NoDriftOverLongRuns) {
  for (std::uint64_t hz : {3'200'000'000ULL, 2'400'000'000ULL, 148'000'000ULL, 200'000'000ULL, 2'000'000'000ULL}) {
    Clock c(hz);
    // One simulated hour of cycles: the edge is within 1 fs of the exact rational time.
    std::uint64_t n = hz * 3600;
    Time t = c.cycle_start(n);
    EXPECT_EQ(t, Time::s(3600)) << hz;
    // Round trip cycle -> time -> cycle at many points, including far ones.
    for (std::uint64_t k : {std::uint64_t{1}, std::uint64_t{7}, std::uint64_t{1000003}, n / 3, n - 1, n}) {
      EXPECT_EQ(c.cycle_at(c.cycle_start(k)), k) << hz << " " << k;
      if (k > 0) {
        EXPECT_EQ(c.cycle_at(c.cycle_start(k) - Time::fs(1)), k - 1) << hz << " " << k;
      }
    }
  }
}

TEST(Clock, EdgesAndDelays) {
  Clock c(2'400'000'000);
  Time t = c.cycle_start(10) + Time::fs(5);
  EXPECT_EQ(c.next_edge(t), c.cycle_start(11));
  EXPECT_EQ(c.next_edge(c.cycle_start(10)), c.cycle_start(10));
  EXPECT_EQ(t + c.delay_cycles_from(t, 4), c.cycle_start(15));
  EXPECT_THROW(Clock(0), std::invalid_argument);
}
