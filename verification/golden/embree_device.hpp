#pragma once
// An Embree 3 device and scene with RAII and errors turned into exceptions (Embree reports
// errors through a callback; without one they are silently lost).
#include <embree3/rtcore.h>

#include <stdexcept>
#include <string>

namespace rtlm::golden {

class EmbreeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class EmbreeDevice {
 public:
  EmbreeDevice();
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;
  RTCDevice get() const { return dev_; }
  // Throws EmbreeError if Embree recorded an error since the last check.
  void check(const char* what) const;

 private:
  RTCDevice dev_ = nullptr;
};

}  // namespace rtlm::golden
