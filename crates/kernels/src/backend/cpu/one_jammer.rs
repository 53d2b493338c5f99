//! The two hot loops of the presets' case, one jammer under the ideal model, which are most
//! of a paper-scale solve:
//! - [`step`], the MM step: every element's update v_i = ω_i/|ω_i|, with
//!   ω_i = λ v_i + x̄_k,i b_k − x̄_j,i b_j, then the cascade sums x_kᵀv and x_jᵀv of the
//!   result;
//! - [`family_point`], one point of the family search: v_i = e^{jφ} g_i/|g_i| with
//!   g_i = x̄_k,i − t x̄_j,i, the amplitudes and their derivatives in Re t and Im t.
//!
//! With AVX (checked at run time) the elements go two or four at a time in 256-bit
//! registers; without it the same arithmetic runs one element at a time. Both paths do the
//! same IEEE operations on every element in the same order (each sum in two chains, the even
//! elements' and the odd ones'), and no fused multiply-add (which rounds once where a
//! product and a sum round twice), so they give the same bits (`tests` below compares them).

use num_complex::Complex64;

/// The update into `next` and the sums (x_kᵀnext, x_jᵀnext), `b_k` = η s_k, `b_j` = s_j.
pub(super) fn step(
    x_k: &[Complex64],
    x_j: &[Complex64],
    v: &[Complex64],
    b: [Complex64; 2],
    lambda: f64,
    next: &mut [Complex64],
) -> (Complex64, Complex64) {
    let m = next.len();
    assert!(x_k.len() == m && x_j.len() == m && v.len() == m);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just above; the lengths are equal, asserted.
        return unsafe { avx::step(x_k, x_j, v, b, lambda, next) };
    }
    step_portable(x_k, x_j, v, b, lambda, next)
}

/// [`step`] one element at a time: what runs without AVX, and the tests' reference.
fn step_portable(
    x_k: &[Complex64],
    x_j: &[Complex64],
    v: &[Complex64],
    b: [Complex64; 2],
    lambda: f64,
    next: &mut [Complex64],
) -> (Complex64, Complex64) {
    for i in 0..next.len() {
        next[i] = update(v[i], x_k[i], x_j[i], b, lambda);
    }
    sums_from(x_k, x_j, next, 0, [Complex64::new(0.0, 0.0); 4])
}

/// The cascade sums (x_kᵀv, x_jᵀv), in the same two chains as [`step`]'s, so that they
/// give the bits `step` returned for the `v` it wrote.
pub(super) fn sums(
    x_k: &[Complex64],
    x_j: &[Complex64],
    v: &[Complex64],
) -> (Complex64, Complex64) {
    assert!(x_k.len() == v.len() && x_j.len() == v.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just above; the lengths are equal, asserted.
        return unsafe { avx::sums(x_k, x_j, v) };
    }
    sums_from(x_k, x_j, v, 0, [Complex64::new(0.0, 0.0); 4])
}

/// One element's update: ω over its modulus, or `v` where ω = 0 (an element with no
/// gradient keeps its phase). 1/|ω| is formed once and multiplies both parts.
#[inline(always)]
fn update(
    v: Complex64,
    x_k: Complex64,
    x_j: Complex64,
    b: [Complex64; 2],
    lambda: f64,
) -> Complex64 {
    let omega = lambda * v + x_k.conj() * b[0] - x_j.conj() * b[1];
    let r = (omega.re * omega.re + omega.im * omega.im).sqrt();
    let inv = 1.0 / r;
    if r > 0.0 {
        Complex64::new(omega.re * inv, omega.im * inv)
    } else {
        v
    }
}

/// The sums from element `from` on, added to `acc`: the even elements' products into
/// acc[0] (x_k) and acc[1] (x_j), the odd ones' into acc[2] and acc[3] (two addition chains
/// each, half as long as one), which end added together.
#[inline(always)]
fn sums_from(
    x_k: &[Complex64],
    x_j: &[Complex64],
    next: &[Complex64],
    from: usize,
    mut acc: [Complex64; 4],
) -> (Complex64, Complex64) {
    let m = next.len();
    let mut i = from;
    while i + 1 < m {
        acc[0] += x_k[i] * next[i];
        acc[1] += x_j[i] * next[i];
        acc[2] += x_k[i + 1] * next[i + 1];
        acc[3] += x_j[i + 1] * next[i + 1];
        i += 2;
    }
    if i < m {
        acc[0] += x_k[i] * next[i];
        acc[1] += x_j[i] * next[i];
    }
    (acc[0] + acc[2], acc[1] + acc[3])
}

/// The family point's sums: s_k, s_j, then ∂s_k/∂Re t, ∂s_k/∂Im t, ∂s_j/∂Re t,
/// ∂s_j/∂Im t (the direct links `c` included in s_k and s_j).
pub(super) type FamilySums = [Complex64; 6];

/// The family point at t, e^{jφ} = `rot`: writes v into `v`, returns its [`FamilySums`].
/// With u_i = g_i/|g_i|, ∂v_i/∂Re t = −(j v_i/|g_i|) Im(ū_i x̄_j,i) and
/// ∂v_i/∂Im t = −(j v_i/|g_i|) Re(ū_i x̄_j,i); where g_i = 0, v_i = e^{jφ} and no
/// derivative.
pub(super) fn family_point(
    x_k: &[Complex64],
    x_j: &[Complex64],
    c: [Complex64; 2],
    t: Complex64,
    rot: Complex64,
    v: &mut [Complex64],
) -> FamilySums {
    let m = v.len();
    assert!(x_k.len() == m && x_j.len() == m);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just above; the lengths are equal, asserted.
        return unsafe { avx::family_point(x_k, x_j, c, t, rot, v) };
    }
    family_sums(x_k, x_j, v, t, rot, 0, family_start(c))
}

/// The two chains' starting sums: the even chain holds the direct links.
fn family_start(c: [Complex64; 2]) -> [FamilySums; 2] {
    let zero = Complex64::new(0.0, 0.0);
    [[c[0], c[1], zero, zero, zero, zero], [zero; 6]]
}

/// One element of the family point: v_i and its two derivatives.
#[inline(always)]
fn family_element(
    x_k: Complex64,
    x_j: Complex64,
    t: Complex64,
    rot: Complex64,
) -> (Complex64, Complex64, Complex64) {
    let zero = Complex64::new(0.0, 0.0);
    let g = x_k.conj() - t * x_j.conj();
    let r = (g.re * g.re + g.im * g.im).sqrt();
    let inv = 1.0 / r;
    if r > 0.0 {
        let u = g.scale(inv);
        let vi = rot * u;
        let base = (Complex64::new(0.0, 1.0) * vi).scale(inv);
        let w = u.conj() * x_j.conj();
        (vi, -base * w.im, -base * w.re)
    } else {
        (rot, zero, zero)
    }
}

/// The family sums from element `from` on (v already written up to it), added to the even
/// and odd chains `acc`.
#[inline(always)]
fn family_sums(
    x_k: &[Complex64],
    x_j: &[Complex64],
    v: &mut [Complex64],
    t: Complex64,
    rot: Complex64,
    from: usize,
    mut acc: [FamilySums; 2],
) -> FamilySums {
    for i in from..v.len() {
        let (vi, d_re, d_im) = family_element(x_k[i], x_j[i], t, rot);
        v[i] = vi;
        let a = &mut acc[i % 2];
        a[0] += x_k[i] * vi;
        a[1] += x_j[i] * vi;
        a[2] += x_k[i] * d_re;
        a[3] += x_k[i] * d_im;
        a[4] += x_j[i] * d_re;
        a[5] += x_j[i] * d_im;
    }
    std::array::from_fn(|q| acc[0][q] + acc[1][q])
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;

    use num_complex::Complex64;

    /// x·y of the two complex numbers in each 128-bit half, (p, q)·(c, d) =
    /// (p c − q d, q c + p d): num-complex's product, its imaginary part's two terms added
    /// in the other order (the same sum).
    #[inline]
    #[target_feature(enable = "avx")]
    fn mul(x: __m256d, y: __m256d) -> __m256d {
        let re = _mm256_movedup_pd(y); // (c, c)
        let im = _mm256_permute_pd::<0b1111>(y); // (d, d)
        let swapped = _mm256_permute_pd::<0b0101>(x); // (q, p)
        _mm256_addsub_pd(_mm256_mul_pd(x, re), _mm256_mul_pd(swapped, im))
    }

    /// Both halves' (re, im) with the imaginary part negated: the conjugates, exactly.
    #[inline]
    #[target_feature(enable = "avx")]
    fn conj(x: __m256d) -> __m256d {
        _mm256_xor_pd(x, _mm256_setr_pd(0.0, -0.0, 0.0, -0.0))
    }

    /// `b` (one complex number) in both halves.
    #[inline]
    #[target_feature(enable = "avx")]
    fn splat(b: Complex64) -> __m256d {
        _mm256_setr_pd(b.re, b.im, b.re, b.im)
    }

    /// ω·(1/|ω|) where `live` (|ω| > 0), else `v`: two elements' updates.
    #[inline]
    #[target_feature(enable = "avx")]
    fn unit(v: __m256d, omega: __m256d, inv: __m256d, live: __m256d) -> __m256d {
        _mm256_blendv_pd(v, _mm256_mul_pd(omega, inv), live)
    }

    /// [`super::step`] with AVX. The slices have equal lengths (checked by the caller).
    #[target_feature(enable = "avx")]
    pub(super) fn step(
        x_k: &[Complex64],
        x_j: &[Complex64],
        v: &[Complex64],
        b: [Complex64; 2],
        lambda: f64,
        next: &mut [Complex64],
    ) -> (Complex64, Complex64) {
        let m = next.len();
        let (b_k, b_j, lam) = (splat(b[0]), splat(b[1]), _mm256_set1_pd(lambda));
        let (one, zero) = (_mm256_set1_pd(1.0), _mm256_setzero_pd());
        // ω of elements i and i + 1, whose v is `vi`.
        let omega = |vi: __m256d, i: usize| {
            let scaled = _mm256_mul_pd(lam, vi);
            let towards = mul(conj(load(x_k, i)), b_k);
            _mm256_sub_pd(_mm256_add_pd(scaled, towards), mul(conj(load(x_j, i)), b_j))
        };
        let mut i = 0;
        while i + 4 <= m {
            let (v_lo, v_hi) = (load(v, i), load(v, i + 2)); // elements (i, i+1), (i+2, i+3)
            let (lo, hi) = (omega(v_lo, i), omega(v_hi, i + 2));
            // Real and imaginary parts of the four, in the order (i, i+2, i+1, i+3).
            let (re, im) = (_mm256_unpacklo_pd(lo, hi), _mm256_unpackhi_pd(lo, hi));
            let r = _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(re, re), _mm256_mul_pd(im, im)));
            let inv = _mm256_div_pd(one, r);
            let live = _mm256_cmp_pd::<_CMP_GT_OQ>(r, zero);
            let lo_unit = unit(
                v_lo,
                lo,
                _mm256_unpacklo_pd(inv, inv),
                _mm256_unpacklo_pd(live, live),
            );
            let hi_unit = unit(
                v_hi,
                hi,
                _mm256_unpackhi_pd(inv, inv),
                _mm256_unpackhi_pd(live, live),
            );
            store(next, i, lo_unit);
            store(next, i + 2, hi_unit);
            i += 4;
        }
        for k in i..m {
            next[k] = super::update(v[k], x_k[k], x_j[k], b, lambda);
        }
        sums(x_k, x_j, next)
    }

    /// [`super::sums`] with AVX: the even elements in each register's low half, the odd
    /// ones in its high half.
    #[target_feature(enable = "avx")]
    pub(super) fn sums(
        x_k: &[Complex64],
        x_j: &[Complex64],
        v: &[Complex64],
    ) -> (Complex64, Complex64) {
        let m = v.len();
        let (mut acc_k, mut acc_j) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        let mut i = 0;
        while i + 2 <= m {
            let u = load(v, i);
            acc_k = _mm256_add_pd(acc_k, mul(load(x_k, i), u));
            acc_j = _mm256_add_pd(acc_j, mul(load(x_j, i), u));
            i += 2;
        }
        let ([k_even, k_odd], [j_even, j_odd]) = (unpack(acc_k), unpack(acc_j));
        super::sums_from(x_k, x_j, v, i, [k_even, j_even, k_odd, j_odd])
    }

    /// [`super::family_point`] with AVX, two elements at a time: the even one in each
    /// register's low half (and chain), the odd one in its high half.
    #[target_feature(enable = "avx")]
    pub(super) fn family_point(
        x_k: &[Complex64],
        x_j: &[Complex64],
        c: [Complex64; 2],
        t: Complex64,
        rot: Complex64,
        v: &mut [Complex64],
    ) -> super::FamilySums {
        let m = v.len();
        let (tt, rr, jj) = (splat(t), splat(rot), splat(Complex64::new(0.0, 1.0)));
        let (one, zero, sign) = (
            _mm256_set1_pd(1.0),
            _mm256_setzero_pd(),
            _mm256_set1_pd(-0.0),
        );
        let [even, odd] = super::family_start(c);
        let mut acc: [__m256d; 6] =
            std::array::from_fn(|q| _mm256_setr_pd(even[q].re, even[q].im, odd[q].re, odd[q].im));
        let mut i = 0;
        while i + 2 <= m {
            let (xk, xj) = (load(x_k, i), load(x_j, i));
            let xj_bar = conj(xj);
            let g = _mm256_sub_pd(conj(xk), mul(tt, xj_bar));
            let squares = _mm256_mul_pd(g, g);
            // |g|² in both lanes of each half: re² + im² and im² + re², the same sum.
            let r = _mm256_sqrt_pd(_mm256_add_pd(squares, _mm256_permute_pd::<0b0101>(squares)));
            let inv = _mm256_div_pd(one, r);
            let live = _mm256_cmp_pd::<_CMP_GT_OQ>(r, zero);
            let u = _mm256_mul_pd(g, inv);
            let vi = mul(rr, u);
            let base = _mm256_xor_pd(_mm256_mul_pd(mul(jj, vi), inv), sign); // −j v/|g|
            let w = mul(conj(u), xj_bar);
            let d_re = _mm256_mul_pd(base, _mm256_permute_pd::<0b1111>(w)); // × Im w
            let d_im = _mm256_mul_pd(base, _mm256_movedup_pd(w)); // × Re w
            let vi = _mm256_blendv_pd(rr, vi, live);
            let (d_re, d_im) = (
                _mm256_blendv_pd(zero, d_re, live),
                _mm256_blendv_pd(zero, d_im, live),
            );
            store(v, i, vi);
            for (a, (x, d)) in acc.iter_mut().zip([
                (xk, vi),
                (xj, vi),
                (xk, d_re),
                (xk, d_im),
                (xj, d_re),
                (xj, d_im),
            ]) {
                *a = _mm256_add_pd(*a, mul(x, d));
            }
            i += 2;
        }
        let halves = acc.map(|x| unpack(x));
        let chains = [halves.map(|h| h[0]), halves.map(|h| h[1])];
        super::family_sums(x_k, x_j, v, t, rot, i, chains)
    }

    /// Elements i and i + 1 of `s` (Complex64 is #[repr(C)] (re, im): four consecutive f64).
    #[inline]
    #[target_feature(enable = "avx")]
    fn load(s: &[Complex64], i: usize) -> __m256d {
        assert!(i + 2 <= s.len());
        // SAFETY: elements i and i + 1 exist (asserted); loadu needs no alignment.
        unsafe { _mm256_loadu_pd(s.as_ptr().add(i).cast::<f64>()) }
    }

    /// Writes elements i and i + 1 of `s`.
    #[inline]
    #[target_feature(enable = "avx")]
    fn store(s: &mut [Complex64], i: usize, x: __m256d) {
        assert!(i + 2 <= s.len());
        // SAFETY: elements i and i + 1 exist (asserted); storeu needs no alignment.
        unsafe { _mm256_storeu_pd(s.as_mut_ptr().add(i).cast::<f64>(), x) }
    }

    /// The two complex numbers of a register.
    #[inline]
    #[target_feature(enable = "avx")]
    fn unpack(x: __m256d) -> [Complex64; 2] {
        let mut lanes = [0.0; 4];
        // SAFETY: `lanes` holds four f64.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), x) };
        [
            Complex64::new(lanes[0], lanes[1]),
            Complex64::new(lanes[2], lanes[3]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random(rng: &mut impl Rng, m: usize, scale: f64) -> Vec<Complex64> {
        (0..m)
            .map(|_| Complex64::new(rng.gen_range(-scale..scale), rng.gen_range(-scale..scale)))
            .collect()
    }

    fn bits(z: &[Complex64]) -> Vec<u64> {
        z.iter()
            .flat_map(|c| [c.re.to_bits(), c.im.to_bits()])
            .collect()
    }

    /// Both paths give the same bits for every length 0…9 and a large one (the vector loop's
    /// tails), with an element whose ω is exactly zero (it keeps its phase).
    #[test]
    fn the_vector_path_gives_the_portable_bits() {
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(7);
        for m in (0..10).chain([150, 2_401]) {
            let zero = Complex64::new(0.0, 0.0);
            let (mut x_k, mut x_j, mut v) = (
                random(&mut rng, m, 1e-3),
                random(&mut rng, m, 1e-2),
                random(&mut rng, m, 1.0),
            );
            let b = [Complex64::new(0.3, -1.7), Complex64::new(-2.1, 0.4)];
            if m > 2 {
                // ω_1 = 0 exactly: v_1 = x_k,1 = x_j,1 = 0.
                (v[1], x_k[1], x_j[1]) = (zero, zero, zero);
            }
            let (mut fast, mut slow) = (
                vec![Complex64::new(9.0, 9.0); m],
                vec![Complex64::new(9.0, 9.0); m],
            );
            let got = step(&x_k, &x_j, &v, b, 0.8, &mut fast);
            let want = step_portable(&x_k, &x_j, &v, b, 0.8, &mut slow);
            assert_eq!(bits(&fast), bits(&slow), "M = {m}");
            assert_eq!(bits(&[got.0, got.1]), bits(&[want.0, want.1]), "M = {m}");
            let again = sums(&x_k, &x_j, &fast);
            assert_eq!(bits(&[again.0, again.1]), bits(&[got.0, got.1]), "M = {m}");
            // And against the formulas written plainly: e^{j arg ω} within 4e-16 (two
            // roundings of the reciprocal and product against one of a division), the sums
            // within 1e-13 of one sequential sum (a different order of M additions).
            for i in 0..m {
                let omega = 0.8 * v[i] + x_k[i].conj() * b[0] - x_j[i].conj() * b[1];
                let want = if omega.norm() > 0.0 {
                    omega / omega.norm()
                } else {
                    v[i]
                };
                assert!((fast[i] - want).norm() < 4e-16, "M = {m}, element {i}");
            }
            let plain =
                |x: &[Complex64]| x.iter().zip(&fast).map(|(x, u)| x * u).sum::<Complex64>();
            let scale = |x: &[Complex64]| x.iter().map(|x| x.norm()).sum::<f64>() + 1e-300;
            assert!(
                (got.0 - plain(&x_k)).norm() <= 1e-13 * scale(&x_k),
                "M = {m}"
            );
            assert!(
                (got.1 - plain(&x_j)).norm() <= 1e-13 * scale(&x_j),
                "M = {m}"
            );
        }
    }

    /// The family point's vector path against its element-by-element one, for lengths
    /// 0…9 and 151 (the tails), with an element whose g is exactly zero.
    #[test]
    fn the_vector_family_point_gives_the_portable_bits() {
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(11);
        let zero = Complex64::new(0.0, 0.0);
        for m in (0..10).chain([151]) {
            let (mut x_k, mut x_j) = (random(&mut rng, m, 1e-3), random(&mut rng, m, 1e-2));
            if m > 2 {
                (x_k[1], x_j[1]) = (zero, zero); // g_1 = 0
            }
            let c = [Complex64::new(1e-4, -3e-4), Complex64::new(0.2, 0.1)];
            let (t, rot) = (Complex64::new(0.03, -0.07), Complex64::from_polar(1.0, 0.4));
            let (mut fast, mut slow) = (vec![zero; m], vec![zero; m]);
            let got = family_point(&x_k, &x_j, c, t, rot, &mut fast);
            let want = family_sums(&x_k, &x_j, &mut slow, t, rot, 0, family_start(c));
            assert_eq!(bits(&fast), bits(&slow), "M = {m}");
            assert_eq!(bits(&got), bits(&want), "M = {m}");
        }
    }
}
