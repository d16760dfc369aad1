//! Bilinear shape functions of the 4-node ANCF shell and the Gauss rules used on it.
//!
//! Nodes A, B, C, D sit at (xi, eta) = (-1,-1), (1,-1), (1,1), (-1,1). The element vector holds
//! 8 three-vectors `q = [r_A, D_A, r_B, D_B, r_C, D_C, r_D, D_D]`; the position field is
//! `r(xi, eta, zeta) = sum_k S_k (r_k + zeta c/2 D_k)` with `c` the total thickness.

/// Nodal parametric coordinates (xi, eta) of A, B, C, D.
pub const NODE_XI: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];

/// Values S_k(xi, eta).
#[inline]
pub fn values(xi: f64, eta: f64) -> [f64; 4] {
    let mut s = [0.0; 4];
    for k in 0..4 {
        s[k] = 0.25 * (1.0 + NODE_XI[k][0] * xi) * (1.0 + NODE_XI[k][1] * eta);
    }
    s
}

/// Derivatives (dS_k/dxi, dS_k/deta).
#[inline]
pub fn derivatives(xi: f64, eta: f64) -> ([f64; 4], [f64; 4]) {
    let mut dx = [0.0; 4];
    let mut de = [0.0; 4];
    for k in 0..4 {
        dx[k] = 0.25 * NODE_XI[k][0] * (1.0 + NODE_XI[k][1] * eta);
        de[k] = 0.25 * (1.0 + NODE_XI[k][0] * xi) * NODE_XI[k][1];
    }
    (dx, de)
}

/// Coefficient vectors `s_xi, s_eta, s_zeta` (one scalar per nodal three-vector) such that
/// `dr/dxi = sum_j s_xi[j] q_j` etc. at (xi, eta, zeta) for total thickness `c` (m).
#[inline]
pub fn coefficient_vectors(xi: f64, eta: f64, zeta: f64, c: f64) -> [[f64; 8]; 3] {
    let s = values(xi, eta);
    let (dx, de) = derivatives(xi, eta);
    let h = 0.5 * c;
    let mut out = [[0.0; 8]; 3];
    for k in 0..4 {
        out[0][2 * k] = dx[k];
        out[0][2 * k + 1] = zeta * h * dx[k];
        out[1][2 * k] = de[k];
        out[1][2 * k + 1] = zeta * h * de[k];
        out[2][2 * k + 1] = h * s[k];
    }
    out
}

/// Position interpolation vector `n` with `r = sum_j n[j] q_j`.
#[inline]
pub fn position_vector(xi: f64, eta: f64, zeta: f64, c: f64) -> [f64; 8] {
    let s = values(xi, eta);
    let mut n = [0.0; 8];
    for k in 0..4 {
        n[2 * k] = s[k];
        n[2 * k + 1] = zeta * 0.5 * c * s[k];
    }
    n
}

/// Gauss-Legendre points and weights on [-1, 1], orders 1 to 5.
pub fn gauss(order: usize) -> (&'static [f64], &'static [f64]) {
    const P1: [f64; 1] = [0.0];
    const W1: [f64; 1] = [2.0];
    const P2: [f64; 2] = [-0.577_350_269_189_625_8, 0.577_350_269_189_625_8];
    const W2: [f64; 2] = [1.0, 1.0];
    const P3: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
    const W3: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
    const P4: [f64; 4] =
        [-0.861_136_311_594_052_6, -0.339_981_043_584_856_3, 0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
    const W4: [f64; 4] =
        [0.347_854_845_137_453_9, 0.652_145_154_862_546_1, 0.652_145_154_862_546_1, 0.347_854_845_137_453_9];
    const P5: [f64; 5] =
        [-0.906_179_845_938_664, -0.538_469_310_105_683, 0.0, 0.538_469_310_105_683, 0.906_179_845_938_664];
    const W5: [f64; 5] = [
        0.236_926_885_056_189_1,
        0.478_628_670_499_366_5,
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
    ];
    match order {
        1 => (&P1, &W1),
        2 => (&P2, &W2),
        3 => (&P3, &W3),
        4 => (&P4, &W4),
        _ => (&P5, &W5),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn partition_of_unity_and_gauss() {
        let s = values(0.3, -0.7);
        assert!((s.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let (dx, de) = derivatives(0.3, -0.7);
        assert!(dx.iter().sum::<f64>().abs() < 1e-15 && de.iter().sum::<f64>().abs() < 1e-15);
        for n in 1..=5 {
            let (p, w) = gauss(n);
            // integrates x^(2n-2) exactly
            let exact = 2.0 / (2 * n - 1) as f64;
            let q: f64 = p.iter().zip(w).map(|(x, w)| w * x.powi(2 * n as i32 - 2)).sum();
            assert!((q - exact).abs() < 1e-14, "order {n}");
        }
    }
}
