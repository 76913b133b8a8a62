// Model first, IT on what is left (docs/pointing.md, "Model, IT and what is written"): the hexapod model
// terms fitted jointly with the OT collimation (ca_x, ca_y) and the constants of eq. (2) (ca, ie), terms
// chosen by k-fold cross-validation, the IT built on the model's residual, the cross-validated rms of
// model alone and model + IT, and an estimate of the measurement noise from the residual's short-scale
// scatter.
#pragma once
#include <string>
#include <vector>
#include "host-sim/pointing/pointing_fit.hpp"

namespace sim {

// Always fitted: the OT collimation (platform frame) and the two constants, with the terms that alias into
// them over El 30-90 deg: the cone tilt (an, aw: at high El the form of the OT signature), the azimuth
// zero ia (xi = cos El, against ca) and gravity gc (eta = cos El, against ie). Without them the OT and the
// constants take up what these errors put there (eq. (2) alone: c_az off by about half the north error).
std::vector<std::string> baseModelTerms();
// Tried one at a time by the selection (hp_* only where the run has several hexpol slices).
std::vector<std::string> candidateModelTerms();

// Model alone: each fold's images predicted by the terms fitted to the other folds. errors = raw + model.
bool crossValidateModel(const std::vector<PointingSample>& raw, const std::vector<std::string>& terms,
                        const std::vector<int>& fold, int k, CvResult& out, std::string& err);

// One candidate's test: CV rms without and with it, and the paired z of the improvement (mean over
// images of |e_without|^2 - |e_with|^2 over its standard error).
struct SelectionStep {
    std::string term;
    double cv_without = 0, cv_with = 0, z = 0;  // rad, rad, 1
    bool kept = false;
};
struct ModelSelection {
    std::vector<std::string> terms;    // kept: the base terms, then the candidates in the order added
    std::vector<SelectionStep> steps;  // the last test of every candidate
    ModelFit fit;                      // the kept terms on every image
    CvResult cv;                       // model alone with the kept terms
};
struct SelectOptions {
    int folds = 10;
    unsigned seed = 1;
    double z_keep = 2.0;  // a term is kept when it lowers the CV rms with a paired z above this
    std::vector<std::string> candidates = candidateModelTerms();
};
// Forward selection (add the candidate with the lowest CV rms while its z > z_keep), then one backward
// pass (drop an added term whose removal does not raise the CV rms with z > z_keep).
bool selectModel(const std::vector<PointingSample>& raw, const SelectOptions& opt, ModelSelection& out, std::string& err);

// The OT signature and constants of eq. (2) from the joint fit, in eq. (2)'s convention (raw error, "star
// minus boresight": C_Az = -ca, C_El = -ie), with standard errors from the fit's covariance.
struct JointOt {
    double a = 0, phi = 0, c_az = 0, c_el = 0;          // rad
    double s_a = 0, s_phi = 0, s_c_az = 0, s_c_el = 0;  // rad
    corr::OtTilt tilt;                                  // B8/B9: (ca_x, ca_y)
};
JointOt jointOt(const ModelFit& f);
// raw + model: what the model leaves (the IT's input, eq. (3) with the model for the OT signature).
std::vector<PointingSample> modelResiduals(const std::vector<PointingSample>& raw, const corr::ModelCoefficients& m);

// The IT variants tried on the model's residual: Renka's interpolant and the smoother at two widths,
// each per slice and (several slices) shared over the slices.
struct ItChoice {
    ShepardOptions shepard;
    bool shared = false;
    std::string name;
};
std::vector<ItChoice> itChoices(int slices);
// Model + IT: in each fold the model (terms fixed) and then the IT on its residual from the other folds.
bool crossValidateCombined(const std::vector<PointingSample>& raw, const std::vector<std::string>& terms,
                           const ItGridSpec& grid, const ItChoice& it, const std::vector<int>& fold, int k,
                           CvResult& out, std::string& err);

// Measurement noise (rad, total on-sky rms like the CV figures, i.e. sqrt(2) x per axis for equal axes):
// at each image the residual's 3-D vector is predicted by a plane (least squares, per component) through
// its `neighbours` nearest images of the same slice; the prediction errors e_i, with variance sigma^2
// (1 + h_i) (h_i the plane's leverage at the image), give sigma^2 = sum |e_i|^2 / sum (1 + h_i). Linear
// structure cancels; what curvature is left at the spacing of the stars biases it up.
double estimateNoise(const std::vector<PointingSample>& residual, int neighbours = 8);

}  // namespace sim
