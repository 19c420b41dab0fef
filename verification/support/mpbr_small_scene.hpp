#pragma once
// A small ray-traced scene for the Mobile-PBR kernel tests: the synthetic room with one object
// filling `share` of the view, default partition (test_mpbr_rt, test_mpbr_program).
#include <utility>

#include "firmware/mpbr/rt_kernel.hpp"
#include "scenes/mpbr/procedural.hpp"

namespace rtlm::testing {

struct SmallRtScene {
  rtlm::mpbr::RtScene scene;
  explicit SmallRtScene(const rtlm::scenes::mpbr::Mesh& obj, double share = 0.12) {
    rtlm::scenes::mpbr::SyntheticScene sc = rtlm::scenes::mpbr::synthetic_indoor({});
    rtlm::scenes::mpbr::PlacementParams pp;
    pp.view_share = share;
    scene = rtlm::mpbr::make_rt_scene(std::move(sc.maps), std::move(sc.camera_image), sc.floor, obj, pp, {},
                                      rtlm::mpbr::PartitionParams{});
  }
};

}  // namespace rtlm::testing
