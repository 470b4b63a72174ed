//! Sample designs on the unit hypercube: the Sobol low-discrepancy sequence (Joe & Kuo 2008
//! direction numbers, Gray-code order: the first point is the origin), optionally scrambled by a
//! random linear matrix and digital shift (Matoušek 1998; the randomisation scipy's
//! `qmc.Sobol(scramble=True)` uses), and Latin hypercube samples. Seeded and reproducible.

/// Joe & Kuo (2008) `new-joe-kuo-6.21201` for dimensions 2 to 21: (degree s, coefficients a,
/// initial direction numbers m_1 … m_s). Dimension 1 is the van der Corput sequence.
const JOE_KUO: [(u32, u32, &[u32]); 20] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
    (6, 19, &[1, 1, 1, 15, 7, 5]),
    (6, 22, &[1, 3, 1, 15, 13, 25]),
    (6, 25, &[1, 1, 5, 5, 19, 61]),
    (7, 1, &[1, 3, 7, 11, 23, 15, 103]),
    (7, 4, &[1, 3, 7, 13, 13, 15, 69]),
];

/// The most dimensions [`sobol`] has direction numbers for.
pub const MAX_SOBOL_DIM: usize = JOE_KUO.len() + 1;

const BITS: usize = 32;

/// The 32 direction numbers of dimension `d` (0-based), bit 31 the first binary digit.
fn directions(d: usize) -> [u32; BITS] {
    let mut v = [0u32; BITS];
    if d == 0 {
        for (k, x) in v.iter_mut().enumerate() {
            *x = 1 << (BITS - 1 - k);
        }
        return v;
    }
    let (s, a, m) = JOE_KUO[d - 1];
    let s = s as usize;
    for k in 0..BITS {
        v[k] = if k < s {
            m[k] << (BITS - 1 - k)
        } else {
            let mut x = v[k - s] ^ (v[k - s] >> s);
            for i in 1..s {
                if (a >> (s - 1 - i)) & 1 == 1 {
                    x ^= v[k - i];
                }
            }
            x
        };
    }
    v
}

/// A seeded generator (SplitMix64): the scrambles and Latin hypercubes draw from it.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// The generator of `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1) (53 bits).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Why a design was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// More dimensions than the direction numbers cover, or none.
    #[error("a Sobol design has 1 to {MAX_SOBOL_DIM} dimensions, {0} asked")]
    Dimensions(usize),
    /// More points than 32-bit digits give.
    #[error("a Sobol design has at most 2^32 points, {0} asked")]
    Points(u64),
}

/// `n` points of the `dim`-dimensional Sobol sequence after skipping `skip`, as rows in
/// [0, 1)^dim; scrambled (linear matrix and digital shift from `seed`) or not.
pub fn sobol(
    n: usize,
    dim: usize,
    skip: u64,
    scramble: Option<u64>,
) -> Result<Vec<Vec<f64>>, DesignError> {
    if dim == 0 || dim > MAX_SOBOL_DIM {
        return Err(DesignError::Dimensions(dim));
    }
    let end = skip + n as u64;
    if end > 1u64 << BITS {
        return Err(DesignError::Points(end));
    }
    let mut v: Vec<[u32; BITS]> = (0..dim).map(directions).collect();
    let mut shift = vec![0u32; dim];
    if let Some(seed) = scramble {
        let mut rng = SplitMix64::new(seed);
        for (d, vd) in v.iter_mut().enumerate() {
            // a random lower-triangular bit matrix with a unit diagonal, on the digits (digit 0
            // the most significant): digit i of the result mixes digits 0 … i
            let rows: Vec<u32> = (0..BITS)
                .map(|i| {
                    let below = if i == 0 {
                        0
                    } else {
                        (rng.next_u64() as u32) & !(u32::MAX >> i)
                    };
                    below | (1 << (BITS - 1 - i))
                })
                .collect();
            for x in vd.iter_mut() {
                let mut y = 0u32;
                for (i, row) in rows.iter().enumerate() {
                    if (row & *x).count_ones() % 2 == 1 {
                        y |= 1 << (BITS - 1 - i);
                    }
                }
                *x = y;
            }
            shift[d] = rng.next_u64() as u32;
        }
    }
    let mut x = vec![0u32; dim];
    // the point of index `skip`: the XOR of the directions of its Gray code's bits
    let gray = skip ^ (skip >> 1);
    for (d, xd) in x.iter_mut().enumerate() {
        for (k, vk) in v[d].iter().enumerate() {
            if (gray >> k) & 1 == 1 {
                *xd ^= vk;
            }
        }
    }
    let scale = 1.0 / (1u64 << BITS) as f64;
    let mut out = Vec::with_capacity(n);
    for i in skip..end {
        out.push(
            x.iter()
                .zip(&shift)
                .map(|(&a, &s)| f64::from(a ^ s) * scale)
                .collect(),
        );
        // the next point in Gray-code order: flip the direction of i's lowest zero bit
        let c = (!i).trailing_zeros() as usize;
        if c < BITS {
            for (d, xd) in x.iter_mut().enumerate() {
                *xd ^= v[d][c];
            }
        }
    }
    Ok(out)
}

/// `n` Latin hypercube points in [0, 1)^dim: each dimension's n strata hit once, in a random
/// order, at a random place in the stratum.
pub fn latin_hypercube(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    let mut out = vec![vec![0.0; dim]; n];
    for d in 0..dim {
        let mut strata: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            strata.swap(i, j);
        }
        for (row, s) in out.iter_mut().zip(strata) {
            row[d] = (s as f64 + rng.uniform()) / n as f64;
        }
    }
    out
}
