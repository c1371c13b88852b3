// Tests of lps::decode::WindowController: band around beacons near the horizon, full frames
// otherwise, hysteresis, loss, periodic rescan, the search's probe bands.
#include "decode/window_controller.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace lps::decode {
namespace {

TrackState beacon(double x, double y, bool identified = true) {
  TrackState t;
  t.identified = identified;
  t.x = x;
  t.y = y;
  return t;
}

WindowControllerConfig no_rescan() {
  WindowControllerConfig c;
  c.rescan_frames = 0;
  return c;
}

TEST(WindowController, StartsWithTheFullSensor) {
  WindowController w(1456, 1088);
  EXPECT_EQ(w.current(), (source::Window{0, 0, 1456, 1088}));
  EXPECT_FALSE(w.windowed());
}

TEST(WindowController, BandAroundBeaconsNearTheHorizon) {
  WindowController w(1456, 1088, no_rescan());
  const std::vector<TrackState> t{beacon(100, 530), beacon(900, 560), beacon(1300, 548)};
  const source::Window b = w.update(t);
  EXPECT_EQ(b.x, 0);
  EXPECT_EQ(b.width, 1456);
  EXPECT_LE(b.y, 530 - 24);
  EXPECT_GE(b.y + b.height, 561 + 24);
  EXPECT_GE(b.height, 96);
  EXPECT_EQ(b.y % 4, 0);
  EXPECT_EQ(b.height % 4, 0);
  EXPECT_TRUE(w.windowed());
}

TEST(WindowController, UnidentifiedTracksDoNotCount) {
  WindowController w(1456, 1088, no_rescan());
  const std::vector<TrackState> t{beacon(100, 530, false)};
  EXPECT_FALSE(w.windowed());
  w.update(t);
  EXPECT_FALSE(w.windowed());
}

TEST(WindowController, BeaconsSpreadVerticallyKeepFullFrames) {
  WindowController w(1456, 1088, no_rescan());
  const std::vector<TrackState> t{beacon(100, 200), beacon(900, 800)};
  EXPECT_EQ(w.update(t), w.full());
}

TEST(WindowController, HysteresisThenFollowsABeaconToTheEdge) {
  WindowController w(1456, 1088, no_rescan());
  const source::Window first = w.update(std::vector<TrackState>{beacon(500, 540)});
  // Small motion: the band stays.
  EXPECT_EQ(w.update(std::vector<TrackState>{beacon(500, 545)}), first);
  // Towards the lower edge: a new band that contains it with margin.
  const double near = first.y + first.height - 4;
  const source::Window next = w.update(std::vector<TrackState>{beacon(500, near)});
  EXPECT_NE(next, first);
  EXPECT_GE(next.y + next.height, near + 24);
}

TEST(WindowController, ReturnsToFullFramesWhenTracksAreLost) {
  WindowControllerConfig c = no_rescan();
  c.lost_frames = 10;
  WindowController w(1456, 1088, c);
  w.update(std::vector<TrackState>{beacon(500, 540)});
  ASSERT_TRUE(w.windowed());
  for (int i = 0; i < 9; ++i) w.update({});
  EXPECT_TRUE(w.windowed());  // a short gap keeps the band
  w.update({});
  EXPECT_FALSE(w.windowed());
}

TEST(WindowController, PeriodicFullFrameRescan) {
  WindowControllerConfig c;
  c.rescan_frames = 100;
  c.rescan_length = 20;
  WindowController w(1456, 1088, c);
  const std::vector<TrackState> t{beacon(500, 540)};
  int full = 0;
  for (int i = 0; i < 400; ++i) {
    w.update(t);
    if (!w.windowed()) ++full;
  }
  EXPECT_GE(full, 3 * 20);
  EXPECT_LE(full, 4 * 21);
}

// Search: full frames cannot decode a 300 fps code, so the controller probes a band around the
// rows where unidentified beacon-like tracks (old enough to have blinked) lie.
TrackState candidate(double x, double y, int age) {
  TrackState t = beacon(x, y, false);
  t.age_frames = age;
  return t;
}

TEST(WindowController, ProbesABandAroundUnidentifiedModulation) {
  WindowControllerConfig c = no_rescan();
  c.probe_frames = 50;
  WindowController w(1456, 1088, c);
  // Young tracks (a glint's) are no candidates; three old ones near row 700, one at row 200.
  EXPECT_FALSE(w.windowed());
  w.update(std::vector<TrackState>{candidate(300, 700, 3)});
  EXPECT_FALSE(w.windowed());
  const std::vector<TrackState> t{candidate(300, 700, 20), candidate(800, 690, 20),
                                  candidate(1200, 712, 20), candidate(600, 200, 20)};
  const source::Window band = w.update(t);
  EXPECT_TRUE(w.probing());
  EXPECT_EQ(band.width, 1456);
  EXPECT_EQ(band.height, 96);
  EXPECT_LE(band.y, 690);
  EXPECT_GE(band.y + band.height, 713);
  for (int i = 0; i < 48; ++i) EXPECT_EQ(w.update({}), band);  // held for the probe
  EXPECT_EQ(w.update({}), band);
  // Nothing identified: full frames, and the same rows are not probed again for a while...
  EXPECT_EQ(w.update({}), w.full());
  EXPECT_FALSE(w.probing());
  EXPECT_EQ(w.update(std::vector<TrackState>{candidate(300, 700, 80)}), w.full());
  // ...but other rows are.
  const source::Window other = w.update(std::vector<TrackState>{candidate(600, 200, 80)});
  EXPECT_TRUE(w.probing());
  EXPECT_LE(other.y, 200);
  EXPECT_GE(other.y + other.height, 201);
}

TEST(WindowController, ABeaconIdentifiedInAProbeGetsItsBand) {
  WindowController w(1456, 1088, no_rescan());
  w.update(std::vector<TrackState>{candidate(300, 540, 20)});
  ASSERT_TRUE(w.probing());
  const source::Window b = w.update(std::vector<TrackState>{beacon(300, 541)});
  EXPECT_FALSE(w.probing());
  EXPECT_TRUE(w.windowed());
  EXPECT_LE(b.y, 541 - 24);
  EXPECT_GE(b.y + b.height, 542 + 24);
}

TEST(WindowController, NoProbesWhenSearchIsOff) {
  WindowControllerConfig c = no_rescan();
  c.probe_frames = 0;
  WindowController w(1456, 1088, c);
  w.update(std::vector<TrackState>{candidate(300, 540, 20)});
  EXPECT_FALSE(w.windowed());
}

TEST(WindowController, BadConfigurationThrows) {
  WindowControllerConfig c;
  c.max_band_height = 10;
  EXPECT_THROW(WindowController(1456, 1088, c), std::invalid_argument);
  EXPECT_THROW(WindowController(0, 1088), std::invalid_argument);
}

}  // namespace
}  // namespace lps::decode
