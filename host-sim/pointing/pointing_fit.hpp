// Pointing-run analysis (seed section 4.2, docs/pointing.md): eq. (1) frame rotation, the OT
// signature fit of eq. (2) at hexpol 0 (optionally with the mount-tilt term), eq. (3) residuals with
// the signature shifted by hexpol (4.2.2), the IT by cubic Shepard per hexpol slice, the k-fold
// cross-validated IT accuracy, the weighted least-squares model fit, and the correction set written.
#pragma once
#include <memory>
#include <string>
#include <vector>
#include "corrections/correction_set.hpp"
#include "host-sim/pointing/pointing_run.hpp"
#include "host-sim/pointing/pointing_shepard.hpp"

namespace sim {

// One image: mount position (rad) and the raw error on the sky (rad) of eq. (1): xi = dAz_raw
// (cross-elevation), eta = dEl_raw, both "star minus OT boresight" (the offset the CCD sees).
struct PointingSample {
    double az = 0, el = 0, hexpol = 0;
    double xi = 0, eta = 0;
    int row = 0;  // index into the run's rows
};
// Eq. (1) with beta = Az + hexpol + gamma.
std::vector<PointingSample> rawErrors(const PointingRun& run);
// Inverse of eq. (1): the CCD offsets (dx, dy) of an on-sky error (xi, eta), same units.
void skyToCcd(double xi, double eta, double az, double hexpol, double gamma, double& dx, double& dy);

// Eq. (2) (+ the 4.2.1 mount-tilt term B (cos(Az + psi) sin El, cos(Az + psi + pi/2))), rad.
struct OtFit {
    double c_az = 0, c_el = 0, a = 0, phi = 0;
    double s_c_az = 0, s_c_el = 0, s_a = 0, s_phi = 0;  // standard errors
    bool with_tilt = false;
    double b = 0, psi = 0, s_b = 0, s_psi = 0;
    int n = 0;            // images at hexpol 0 used
    double rms = 0;       // total on-sky rms of the fit's residuals (rad)
    double cond = 0;      // condition number of the column-normalised design matrix
    // The OT tilt (corr::OtTilt, B8/B9, "true minus mount") that compensates this signature.
    corr::OtTilt tilt() const;
};
constexpr double kHexpolZeroTol = 0.01 * 3.14159265358979323846 / 180.0;  // rad: "hexpol 0"
bool fitOtSignature(const std::vector<PointingSample>& s, bool with_tilt, OtFit& out, std::string& err);
// The OT collimation signature with Az -> Az + hexpol (includes C_Az, C_El; not the tilt term).
void otSignature(const OtFit& f, double az, double hexpol, double& xi, double& eta);
// Eq. (3) / 4.2.2: raw - signature(Az + hexpol) + C, for every image.
std::vector<PointingSample> itResiduals(const std::vector<PointingSample>& s, const OtFit& f);
// Total on-sky rms sqrt(mean(xi^2 + eta^2)) (rad).
double skyRms(const std::vector<PointingSample>& s);

// IT grid: Az nodes every az_step over 360 deg, El nodes el_min..el_max every el_step, and one
// hexpol slice per distinct hexpol of the run. SPEC = "AZSTEP,ELMIN,ELMAX,ELSTEP" in deg.
struct ItGridSpec {
    double az_step_deg = 10, el_min_deg = 30, el_max_deg = 90, el_step_deg = 5;
};
bool parseItGridSpec(const std::string& spec, ItGridSpec& out, std::string& err);
// Distinct hexpols (rad, sorted; values within kHexpolZeroTol are one slice).
std::vector<double> hexpolSlices(const std::vector<PointingSample>& s);

// Fills `t` with the IT correction ("true minus mount", coordinate dAz) that cancels the residuals:
// per slice, the 3-D error vector field is interpolated by cubic Shepard on the sky and projected
// on the grid node's (Az, El) directions. Each slice needs at least 10 images. `shared`: one field from
// the images of every slice (a star seen at several hexpols is one node, its mean), the same in each
// slice: for residuals the hexpol terms have already taken the hexpol dependence off.
bool buildIt(const std::vector<PointingSample>& residuals, const ItGridSpec& grid, const std::vector<double>& pols,
             const ShepardOptions& opt, corr::InterpolationTable& t, std::string& err, bool shared = false);
// The on-sky correction (xi, eta) the table gives at (az, el, hexpol) (trilinear, the ACU's lookup).
void itSkyCorrection(const corr::InterpolationTable& t, double az, double el, double hexpol, double& xi, double& eta);

// k-fold cross-validation of the whole chain (OT fit and IT from the other folds, each image predicted
// by the table built without it, through the ACU's trilinear lookup). Folds by a seeded shuffle.
struct CvResult {
    double rms = 0;  // rad, total on-sky
    int folds = 0, predicted = 0;
    std::vector<PointingSample> errors;  // prediction errors (raw - predicted), per image
};
// Fold of each image for k-fold cross-validation: a shuffle seeded by `seed`, image idx[i] in fold i % k.
std::vector<int> cvFolds(int n, int k, unsigned seed);
// The training images of fold f: every image whose fold is not f.
std::vector<PointingSample> trainingImages(const std::vector<PointingSample>& raw, const std::vector<int>& fold, int f);
// With `pre_terms` non-empty the pre-IT model is fitted in each fold too (from the training images only)
// and added to the prediction.
bool crossValidateIt(const std::vector<PointingSample>& raw, bool with_tilt, const ItGridSpec& grid,
                     const ShepardOptions& opt, int k, unsigned seed, CvResult& out, std::string& err,
                     const std::vector<std::string>& pre_terms = {});

// Weighted least squares of corrections model terms (corr::ModelCoefficients) to "true minus mount"
// = -raw. Columns are normalised; Tikhonov adds lambda^2 |x|^2 on the normalised coefficients; IRLS
// (Tukey biweight, c = 4.685 robust sigma) down-weights outliers; weight-0 images count as rejected.
struct ModelFitOptions {
    std::vector<std::string> terms = {"ca", "ie", "ia", "an", "aw", "ca_x", "ca_y", "npae", "gc", "gs", "tc", "ts", "hp_xi", "hp_eta", "ea", "ee"};
    double tikhonov = 0.0;
    bool irls = false;
    int irls_iterations = 20;
};
struct TermEstimate {
    std::string name;
    double value = 0, sigma = 0;  // rad (hp_*: rad/rad)
    bool determined = true;       // false: the data do not constrain it (e.g. hexpol terms at hexpol 0)
};
struct ModelFit {
    std::vector<TermEstimate> terms;
    corr::ModelCoefficients coef;
    double cond = 0;               // 2-norm condition number, normalised columns
    double sky_rms = 0, psd = 0;   // rad: sqrt(RSS/N), sqrt(RSS/(N - p/2)), N images, p terms
    int n_used = 0, n_rejected = 0;
    std::vector<double> weights;   // per image (IRLS), 1 without
    Eigen::MatrixXd cov;           // covariance of the terms' values (rad^2, opt.terms order; 0 where undetermined)
};
bool fitModel(const std::vector<PointingSample>& raw, const ModelFitOptions& opt, ModelFit& out, std::string& err);
// A term's on-sky basis (xi, eta) at a position, through corr::modelOffset.
bool modelBasis(const std::string& term, double az, double el, double hexpol, double& xi, double& eta);

// The pre-IT model (docs/pointing.md, "Several hexpols"): model terms fitted to the eq. (3) residuals
// before gridding, so that the IT only carries what they do not. Fig. 11's hexpol-linear error is a
// constant dEl per slice, which is singular at the zenith as a vector field on the sky (e_El turns with
// Az there): the sky Shepard cannot reproduce it near the zenith, a model term can. `adjusted` gets the
// residuals minus what the fitted terms explain (the IT input); terms the data do not determine (hexpol
// terms at one slice) stay 0. Empty `terms`: `adjusted` = residuals, `fit.coef` all 0.
inline std::vector<std::string> defaultPreItTerms() { return {"hp_xi", "hp_eta"}; }
bool fitPreItModel(const std::vector<PointingSample>& residuals, const ModelFitOptions& opt, ModelFit& fit,
                   std::vector<PointingSample>& adjusted, std::string& err);

// Correction set: mode optical, enabled ot + it; OT tilt from the signature, the IT, and with `model`
// its coefficients, enabled (hextool passes the pre-IT model: the full model overlaps the IT).
std::unique_ptr<corr::CorrectionSet> makeCorrectionSet(const OtFit& ot, const corr::InterpolationTable& it,
                                                       const ModelFit* model, const std::string& label);
std::string formatSet(const corr::CorrectionSet& s);

}  // namespace sim
