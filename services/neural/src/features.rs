//! The scale-free features of equation 9 (the paper's section 3.2), and how the landing
//! loop sees the object (through vision's edge circle once the image border cuts it).
//!
//! Why these features: the camera sees ξx = f·dx/dz, ξy = f·dy/dz and ξA = f²A/dz², with the
//! object's area A and the focal length f unknown. ξ'x = ξx/√ξA = dx/√A, ξ'y = ξy/√ξA = dy/√A
//! and ξ'z = 1/√ξA = dz/(f√A) are the distance components, each scaled by a constant. A
//! polynomial fit of a feature over time has coefficients v_j = c·a_j of the distance's, so
//! the ratio a0/a1 (the time it would take to close the distance at the present rate, with a
//! minus sign) is the same from the features as from the true distance: depth is not needed,
//! and neither is the object's size.
//!

use gannet_schema::{Observation, Xi};

/// The object as the landing loop sees it in `o`: its centroid and area while it is whole in
/// view; once the image border cuts it, the disc through its visible edge (vision's
/// [`Observation::edge`]); `None` when neither shows (not seen, or the image all covered).
///
/// The edge circle keeps the approach in sight much longer: a disc that sits off-centre
/// touches the border from about 2.8 radii away (at the 0.3 half-image offset the goals may
/// have), but some of its edge stays in the image down to about 1.1 radii.
pub fn landing_view(o: &Observation) -> Option<Xi> {
    match (o.visible, o.touches_border) {
        (true, false) => Some(o.xi),
        (true, true) => o.edge,
        (false, _) => None,
    }
}

/// The scale-free features (ξ'x, ξ'y, ξ'z) of equation 9, or `None` when nothing is seen (an
/// area that is not positive and finite).
pub fn scale_free(xi: &Xi) -> Option<[f64; 3]> {
    if !(xi.area_px > 0.0) || !xi.area_px.is_finite() {
        return None;
    }
    let s = xi.area_px.sqrt();
    Some([xi.x_px / s, xi.y_px / s, 1.0 / s])
}
