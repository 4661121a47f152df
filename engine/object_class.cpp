#include "engine/object_class.hpp"

#include <array>

namespace campos::engine {
namespace {

constexpr std::array<std::string_view, kObjectClassCount> kNames = {
    "unknown", "person", "bicycle", "car", "motorcycle", "bus", "truck"};

}  // namespace

std::string_view ClassName(ObjectClass cls) {
  const auto i = static_cast<std::size_t>(cls);
  return i < kNames.size() ? kNames[i] : kNames[0];
}

std::optional<ObjectClass> ParseClass(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) return static_cast<ObjectClass>(i);
  }
  return std::nullopt;
}

std::optional<ObjectClass> FromCocoLabel(int label) {
  switch (label) {
    case 0:
      return ObjectClass::kPerson;
    case 1:
      return ObjectClass::kBicycle;
    case 2:
      return ObjectClass::kCar;
    case 3:
      return ObjectClass::kMotorcycle;
    case 5:
      return ObjectClass::kBus;
    case 7:
      return ObjectClass::kTruck;
    default:
      return std::nullopt;
  }
}

}  // namespace campos::engine
