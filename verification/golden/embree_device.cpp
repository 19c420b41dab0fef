#include "verification/golden/embree_device.hpp"

#include <fmt/format.h>

namespace rtlm::golden {

namespace {
const char* error_name(RTCError e) {
  switch (e) {
    case RTC_ERROR_NONE: return "none";
    case RTC_ERROR_UNKNOWN: return "unknown";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "?";
}
}  // namespace

EmbreeDevice::EmbreeDevice() {
  // One build thread: golden results must not depend on the host's core count.
  dev_ = rtcNewDevice("threads=1");
  if (!dev_) throw EmbreeError(fmt::format("cannot create an Embree device: {}", error_name(rtcGetDeviceError(nullptr))));
}

EmbreeDevice::~EmbreeDevice() {
  if (dev_) rtcReleaseDevice(dev_);
}

void EmbreeDevice::check(const char* what) const {
  const RTCError e = rtcGetDeviceError(dev_);
  if (e != RTC_ERROR_NONE) throw EmbreeError(fmt::format("Embree error in {}: {}", what, error_name(e)));
}

RTCScene commit_robust_scene(const EmbreeDevice& dev, RTCGeometry geom) {
  rtcCommitGeometry(geom);
  dev.check("rtcCommitGeometry");
  RTCScene scene = rtcNewScene(dev.get());
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  dev.check("rtcCommitScene");
  return scene;
}

std::optional<RTCRayHit> intersect1(RTCScene scene, glm::vec3 org, glm::vec3 dir, float tnear,
                                    float tfar) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = org.x;
  rh.ray.org_y = org.y;
  rh.ray.org_z = org.z;
  rh.ray.dir_x = dir.x;
  rh.ray.dir_y = dir.y;
  rh.ray.dir_z = dir.z;
  rh.ray.tnear = tnear;
  rh.ray.tfar = tfar;
  rh.ray.mask = 0xffffffffu;
  rh.ray.flags = 0;
  rh.ray.time = 0.0f;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  return rh;
}

}  // namespace rtlm::golden
