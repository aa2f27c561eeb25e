#pragma once
// Putting a word onto a structure: the word's shapes, in metres of the word's own local frame,
// are moved so its centroid sits on the structure's centroid, mirrored and rotated as the
// alignment says, in the structure's local metric frame; only then are they taken back to
// longitude/latitude and into the layer's CRS. Rotating lon/lat or Web-Mercator coordinates
// directly would be wrong by metres (their units are not the same length in every direction).
#include <optional>
#include <vector>

#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "similarity/align.hpp"

namespace urbandict::reconstruct {

// How a word is laid onto a structure, in the convention of similarity::compare(word, structure):
// mirror y -> -y about the word's centroid (when mirrored), then rotate counter-clockwise by
// rotation_deg, then translate the centroid onto the structure's.
struct placement {
  geom::point word_centroid;       // in the word's local frame, metres
  geom::point target_centroid;     // in the structure's local frame, metres
  double rotation_deg = 0;
  bool mirrored = false;
};

geom::local_shape place(const geom::local_shape& word_shape, const placement& p);

// The error of `member` under `word` at the alignment c = compare(word, member), measured on
// the shapes themselves: the RMS difference of the member's N rays (about its centroid, as its
// signature casts them) and those of the word placed on it as the instance is written, both
// channels, combined as compare() combines them (similarity::error_of_residuals). The spectra
// see the word's rays turned by trigonometric interpolation, which cannot show a boundary a ray
// meets only after the turn: a ray along a radial edge jumps from its near end to its far end,
// so a turn of a tenth of a degree can move one ray by tens of metres. An independent check
// casts rays on the written geometry in the layer's coordinates, and so does this: the N rays
// start from the layer CRS's x axis, turned by `layer_turn` radians from the local frame's
// (geom::layer_axis_turn at the member). (Held to the larger of that and the local frame's own
// N rays, which sample the same boundary half a ray apart at Prague in UTM, the diverse
// 10 000-plot cities took 4-8 % more words for a check that no script casts.) `pw`, `pm`: the
// two structures' prepared signatures. `c` is compare(word, member), its rotation possibly
// turned: its distance must be compare()'s, whose other terms (image, height) the error keeps.
double shape_error(const geom::structure& word, const similarity::prepared& pw, const geom::structure& member, const similarity::prepared& pm,
                   const similarity::comparison& c, const similarity::compare_options& o, double layer_turn);

// The alignment's rotation (degrees, as in compare()) turned to fit the word's placed vertices
// onto the member's: each placed vertex is matched to the member's nearest, and the turn about
// the member's centroid that best fits the matched pairs (least squares) is applied; three
// rounds. Meant for copies of one shape, whose nearest vertices are the same corners once the
// spectra's angle is close; on the tiled cities it rescued fewer instances than the turns of
// held_alignment, which are tried after it.
double snapped_rotation(const geom::structure& word, const similarity::prepared& pw, const geom::structure& member, const similarity::prepared& pm,
                        const similarity::comparison& c);

// The member's side of shape_error: its parcel's and its buildings' rays in either set, each
// cast the first time it is asked for, then kept for every word and rotation it is measured
// against (the words' cover measures one member against several words in a row).
class member_rays {
public:
  member_rays(const geom::structure& member, const similarity::prepared& pm, double layer_turn);
  const geom::structure& member() const { return m_member; }
  double layer_turn() const { return m_layer_turn; }
  const placement& back() const { return m_back; }  // the turn by -layer_turn about the centroid
  const std::vector<double>& parcel(int set);     // set 0: the local frame's rays; 1: the layer's
  const std::vector<double>& buildings(int set);

private:
  const geom::structure& m_member;
  geom::point m_origin;
  std::size_t m_n;
  double m_layer_turn;
  placement m_back;
  std::optional<std::vector<double>> m_parcel[2], m_buildings[2];
};

// The alignment of `member` under `word` an instance is written with, and the error it is held
// to (its distance): `found` = compare(word, member) with its error measured on the shapes
// (shape_error; the spectra's sampled error is the search's estimate of it). When that is
// beyond eps and there is no image term, the rotation fitted to the vertices (snapped_rotation)
// is tried; then, if `turns` is set and the error at found's angle is within 2 % of eps, turns
// of up to a degree either way, in steps of 0.025 degrees, nearest first. The first within eps
// is returned, else the better of found's and the vertices' with an error beyond eps (not always
// its whole error: once beyond eps, what is left is not measured). (Without an image term
// nothing else in the distance turns: the height term stays and the rays are measured at the
// new angle.)
similarity::comparison held_alignment(const geom::structure& word, const similarity::prepared& pw, const geom::structure& member,
                                      const similarity::prepared& pm, const similarity::comparison& found, const similarity::compare_options& o,
                                      double layer_turn, double eps, bool turns = true);
// The same, with the member's rays (and its layer turn) kept in `rays`, made with pm.
similarity::comparison held_alignment(const geom::structure& word, const similarity::prepared& pw, member_rays& rays,
                                      const similarity::prepared& pm, const similarity::comparison& found, const similarity::compare_options& o,
                                      double eps, bool turns = true);

// A local shape as a GEOS MultiPolygon in the same metres (for IoU and Hausdorff).
geom::geometry_ptr local_geometry(const geom::geos_context& geos, const geom::local_shape& shape);

struct fit {
  double iou = 0;           // area of intersection / area of union, in ground metres
  double hausdorff_m = 0;   // symmetric Hausdorff distance of the boundaries (densified)
};

// How well `placed` covers `original` (both in the same local frame). Null when GEOS fails on
// the overlay (the caller reports the pair instead of writing a number it does not have).
std::optional<fit> measure_fit(const geom::geos_context& geos, const geom::local_shape& original, const geom::local_shape& placed);

// The symmetric Hausdorff distance of the two shapes' boundaries, densified as GEOS's
// GEOSHausdorffDistanceDensify_r(fraction 0.25) densifies them: the same points and the same
// maximum, found without measuring every point against every segment. Null if either has no ring.
std::optional<double> hausdorff_distance(const geom::local_shape& a, const geom::local_shape& b);

// The area of intersection over union only (cheaper: no Hausdorff), or null on a GEOS failure.
std::optional<double> iou(const geom::geos_context& geos, const geom::local_shape& original, const geom::local_shape& placed);

// A local shape (frame centred at origin_lonlat) as 2D WKB MultiPolygon in the layer's CRS;
// empty if PROJ cannot take it there.
std::vector<unsigned char> layer_wkb(const geom::geos_context& geos, const geom::metric_frame& frame, const geom::local_shape& shape,
                                     geom::point origin_lonlat);

}  // namespace urbandict::reconstruct
