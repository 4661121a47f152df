// What a target is: the classes campos tells apart, from the detector to the dashboard.
// The motion detector cannot tell what moves: its detections are kUnknown. A CNN detector names
// one of the COCO classes kept here (persons and road vehicles); its other classes are dropped.
// Tracks take the class their detections agree on, and fusion associates tracks of one class
// only (kUnknown goes with any class).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace campos::engine {

enum class ObjectClass : std::uint8_t {
  kUnknown = 0,
  kPerson,
  kBicycle,
  kCar,
  kMotorcycle,
  kBus,
  kTruck,
};

inline constexpr int kObjectClassCount = 7;

// "unknown", "person", "bicycle", "car", "motorcycle", "bus", "truck": the `class` field of the
// REST API, the stream and the exports.
std::string_view ClassName(ObjectClass cls);
// The inverse of ClassName; nothing for any other text.
std::optional<ObjectClass> ParseClass(std::string_view name);
// The class of a COCO label (0 person, 1 bicycle, 2 car, 3 motorcycle, 5 bus, 7 truck); nothing
// for the labels campos does not keep.
std::optional<ObjectClass> FromCocoLabel(int label);
// True when targets of classes `a` and `b` may be one target: the same class, or either unknown.
constexpr bool ClassesCompatible(ObjectClass a, ObjectClass b) {
  return a == b || a == ObjectClass::kUnknown || b == ObjectClass::kUnknown;
}

}  // namespace campos::engine
