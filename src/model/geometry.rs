//! Positions, distances and the far-field response of the IRS's uniform planar array.

use num_complex::Complex64;

pub use crate::scenario::distance;

/// The IRS: a uniform planar array in the x–z plane, element i = i_x · M_z + i_z.
#[derive(Clone, Debug)]
pub struct IrsArray {
    /// Reference point q_r (element (0, 0), a corner of the array), in m.
    pub position: [f64; 3],
    /// Elements along x, M_x.
    pub elements_x: usize,
    /// Elements along z, M_z.
    pub elements_z: usize,
    /// Element spacing d, in m.
    pub spacing_m: f64,
    /// Carrier wavelength λ, in m.
    pub wavelength_m: f64,
}

impl IrsArray {
    /// Number of elements M = M_x · M_z (0 means no IRS).
    pub fn elements(&self) -> usize {
        self.elements_x * self.elements_z
    }

    /// Distance to `p` and the steering vector a(p) (docs/model.md, "Element indexing and the far-field response"):
    /// `a(p)[i] = exp(−j2πD/λ) · exp(−j2πd(i_x φ_x + i_z φ_z)/λ)`, written into `out`
    /// (M entries); returns D = ‖p − q_r‖ in m.
    pub fn response(&self, p: &[f64; 3], out: &mut [Complex64]) -> f64 {
        debug_assert_eq!(out.len(), self.elements());
        let r = &self.position;
        let dist = distance(p, r);
        let phi_x = (p[0] - r[0]) / dist;
        let phi_z = (p[2] - r[2]) / dist;
        let k = 2.0 * std::f64::consts::PI / self.wavelength_m;
        let common = Complex64::from_polar(1.0, -k * dist);
        let step_x = -k * self.spacing_m * phi_x;
        let step_z = -k * self.spacing_m * phi_z;
        // u_x ⊗ u_z, built from the two factors: M products, M_x + M_z exponentials.
        let u_z: Vec<Complex64> = (0..self.elements_z)
            .map(|iz| Complex64::from_polar(1.0, step_z * iz as f64))
            .collect();
        for (ix, row) in out.chunks_exact_mut(self.elements_z).enumerate() {
            let ux = common * Complex64::from_polar(1.0, step_x * ix as f64);
            for (slot, uz) in row.iter_mut().zip(&u_z) {
                *slot = ux * uz;
            }
        }
        dist
    }
}
