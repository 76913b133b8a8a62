// sim::PlantFile: the realistic plant's parameters (jack drive train, platform mass, wind) read from
// a plant file (docs/plant.md: sections [jack], [platform], [wind]; a [servo] section is the
// controller's gains, read by fw::parseServoGains). Bounded reader, FILE:LINE errors.
#pragma once
#include <string>
#include "firmware/servo_law.hpp"
#include "host-sim/sim/jack_mechanics.hpp"
#include "host-sim/sim/wind.hpp"

namespace sim {

struct PlantFile {
    JackMechParams mech;       // mech.enabled is set by a successful load
    kin::MassModel mass;
    WindParams wind;
    fw::ServoGains gains;      // from the [servo] section (defaults when absent)
    bool has_servo = false;
    std::string path;
};

constexpr std::size_t kMaxPlantFileBytes = 64 * 1024;
// Parses text; on error returns false with "NAME:LINE: reason" in error and leaves out untouched.
bool parsePlant(const std::string& text, const std::string& name, PlantFile& out, std::string& error);
// Reads a regular file of at most kMaxPlantFileBytes and parses it.
bool loadPlant(const std::string& path, PlantFile& out, std::string& error);

}  // namespace sim
