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

}  // namespace rtlm::golden
