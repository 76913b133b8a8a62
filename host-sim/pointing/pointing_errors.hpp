// Injected pointing errors of the simulated pointing run (host-sim/errors/default.errors,
// docs/pointing.md): the file format, the plant-side setup (u-joint and jack errors) and the optical
// errors applied to the plant's true pointing axis to give the OT's true line of sight.
#pragma once
#include <memory>
#include <random>
#include <string>
#include <vector>
#include "corrections/correction_set.hpp"
#include "kinematics/geometry.hpp"

namespace sim {

struct PointingErrors {
    double ot_tilt_arcmin = 9.0;         // OT tilt to the pointing axis (platform frame)
    double ot_tilt_dir_deg = 35.0;       // its direction in the platform frame, from +x toward +y
    double cone_tilt_arcmin = 0.2;       // foundation/cone tilt (top toward cone_tilt_az_deg)
    double cone_tilt_az_deg = 120.0;
    double north_arcmin = 1.0;           // cone rotated east of north by this
    double cone_gravity_arcmin = 0.5;    // support-cone deflection: the mount tips toward Az by G cos El
    double ujoint_sigma_mm = 0.3;        // u-joint centre errors, each axis, lower and upper joints (1 sigma)
    double pitch_um = 30.0;              // jack pitch error (B1 form): 1 sigma amplitude of a1..a3 per jack
    double plant_temp_c = 5.0;           // thermal state: the jacks' and sensors' temperature
    double alpha_error_pct = 3.0;        // true steel alpha differs from the ACU's 12e-6/K by this
    double saddle_arcmin = 0.25;         // saddle deformation OT wiggle at El 60 (scales with cos El / cos 60)
    double saddle_phase_deg = 20.0;
    double hexpol_el_arcmin_per_deg = 0.1;  // Fig. 11: elevation error linear in hexpol
    double ca_arcmin = 0.0;              // constant cross-elevation offset, true minus mount (model term CA)
    double ie_arcmin = 0.0;              // constant elevation offset (elevation zero), true minus mount (IE)
    double noise_arcsec = 1.0;           // CCD centroid noise, each axis (1 sigma)
    double gamma_deg = 0.7;              // CCD rotation to the sky (eq. 1)
};

// `key value` lines, `#` comments; every key optional (defaults above), each at most once.
// On error returns false with "NAME:LINE: reason" and leaves `out` untouched.
bool parsePointingErrors(const std::string& text, const std::string& name, PointingErrors& out, std::string& err);
std::string formatPointingErrors(const PointingErrors& e);

// The plant: true geometry with random u-joint errors, jack errors (pitch, thermal alpha) (seeded).
struct PlantErrors {
    kin::GeometryParams true_geometry;
    corr::JackParams jack;   // plant_jack_errors for SimConfig
    double temperature_k = 0;
};
PlantErrors makePlantErrors(const PointingErrors& e, unsigned seed);

// The known corrections the ACU runs during a first pointing run: jack pitch 0, thermal and rotation
// (beta_ref at the nominal neutral twist); radio mode; no OT, no IT, no model.
std::unique_ptr<corr::CorrectionSet> pointingBaseSet();

// The OT's true line of sight (unit vector, base frame) from the plant's true pose, plus the optical
// and structural errors; ccd_x, ccd_y get the CCD axes on the sky (unit vectors).
void otLineOfSight(const PointingErrors& e, const kin::Geometry& true_geo, const kin::Pose& true_pose, double az,
                   double el, double hexpol, kin::Vec3& los, kin::Vec3& ccd_x, kin::Vec3& ccd_y);

// The collimation a pointing run can see (docs/pointing.md, "What the OT fit recovers"): the injected
// OT tilt plus the tilt of the true pointing axis against the nominal one that the u-joint position
// errors cause. For each commanded pose the ACU's lengths (nominal IK) are put through the true
// geometry's FK; the true axis minus the commanded direction, in the true platform frame, is averaged
// over the poses: the mean is fixed in the platform (a collimation no run can tell from an OT tilt),
// the spread about it is pose-dependent (it goes to the IT). Amplitudes rad; phases are eq. (2)'s phi
// (the star's offset is minus the tilt: phi = tilt direction + 180 deg), wrapped to (-pi, pi].
struct EffectiveCollimation {
    double ot_x = 0, ot_y = 0;      // injected OT tilt, true platform frame (rad)
    double axis_x = 0, axis_y = 0;  // mean u-joint axis tilt, true platform frame (rad)
    double axis_spread = 0;         // rms over the poses of the axis tilt about its mean (rad)
    // The pose-dependent rest (axis tilt minus its platform mean), on the sky: its mean cross-elevation and
    // elevation (rad, true minus mount), which a joint fit puts into the constants CA and IE.
    double sky_xi = 0, sky_eta = 0;
    int poses = 0;
    double otAmplitude() const;
    double otPhase() const;
    double axisAmplitude() const;
    double amplitude() const;  // |OT + axis|: what eq. (2)'s A should recover
    double phase() const;      // its phi
    // Eq. (2)'s constants (raw error, star minus boresight) of the injected CA, IE: -CA, -IE. (sky_xi, sky_eta
    // are the u-joint errors' share, printed apart: the joint fit gives most of it to the model's other terms.)
    double cAz(const PointingErrors& e) const;
    double cEl(const PointingErrors& e) const;
};
bool effectiveCollimation(const PointingErrors& e, const kin::GeometryParams& true_geometry,
                          const std::vector<kin::MountAngles>& poses, EffectiveCollimation& out, std::string& err);

}  // namespace sim
