//! Pure geometry, below every model: positions in m, the distance between two points, and
//! the extent of a planar array. It knows nothing of scenarios or channels, so that the
//! scenario's rules and the model's physics both measure with the same functions.

/// Euclidean distance in m.
pub fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Distance in m from `p` to the rectangle of a uniform planar array in the x–z plane: the
/// array's reference element (its corner) at `corner`, `elements_x` × `elements_z` elements
/// `spacing_m` apart, stretching toward −x and −z. It is a lower bound on the distance from
/// `p` to every element.
pub fn distance_to_array(
    corner: &[f64; 3],
    elements_x: usize,
    elements_z: usize,
    spacing_m: f64,
    p: &[f64; 3],
) -> f64 {
    let width = |n: usize| n.saturating_sub(1) as f64 * spacing_m;
    let x = p[0].clamp(corner[0] - width(elements_x), corner[0]);
    let z = p[2].clamp(corner[2] - width(elements_z), corner[2]);
    distance(p, &[x, corner[1], z])
}
