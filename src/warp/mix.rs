//! How a one-pass in-between turns pose A's and pose B's samples of one pixel into the
//! pixel laid over the canvas: the [`Mix`] rule a pair rasterizer is generic over, the cases
//! vector kernels compute many pixels at a time ([`WideMix`]), and the two rules besides
//! the morph's: the cross-dissolve and "pose B alone" for what only B shows.

use super::morph::MorphPixel;
use super::texel::unweight;

/// How two samples of one pixel (spread texels, see [`super::texel`]) become the
/// premultiplied pixel laid over the canvas; `None` draws nothing.
pub(crate) trait Mix: Copy {
    /// The pixel from pose A's sample `ta` and pose B's `tb`.
    fn of(&self, ta: u64, tb: u64) -> Option<u64>;

    /// The pixel where only pose B has content, beyond pose A's grid (see
    /// [`super::UncoveredB`]): by default as where A's sample is transparent.
    #[inline(always)]
    fn of_b_alone(&self, tb: u64) -> Option<u64> {
        self.of(0, tb)
    }

    /// What a vector kernel may compute for many pixels at once and get the same bytes
    /// as [`Mix::of`]; `None`: only pixel by pixel.
    fn wide(&self) -> Option<WideMix> {
        None
    }

    /// The morph rule [`Mix::of`] is, for vector kernels that compute it for many pixels
    /// at once with the same bytes; `None`: only pixel by pixel.
    fn morph(&self) -> Option<MorphRule> {
        None
    }
}

/// A morph's per-pixel rule as a vector kernel computes it ([`Mix::morph`]).
#[derive(Clone, Copy, Debug)]
pub(crate) enum MorphRule {
    /// [`MorphPixel::of`]: both poses' samples.
    Both(MorphPixel),
    /// [`MorphPixel::of_b_alone`]: pose B's sample, where only B has content.
    BAlone(MorphPixel),
}

/// The cases of a [`Mix`] vector kernels compute eight pixels at a time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum WideMix {
    /// Every pixel is `(ta * weight_a + tb * weight_b + 128) >> 8` per lane.
    Weighted {
        /// Pose A's weight in 1/256.
        weight_a: u64,
        /// Pose B's weight in 1/256 (the two sum to at most 256).
        weight_b: u64,
    },
    /// A morph whose pixels deep inside both poses (both codes 255) are opaque: their
    /// colour is A's and B's mixed by `agree` (1/256 of B) where no channel differs by
    /// more than `tolerance`, else by `differ`. Other pixels go through [`Mix::of`].
    Interior {
        /// B's weight where the colours agree.
        agree: u64,
        /// B's weight where they differ.
        differ: u64,
        /// The largest channel difference that still agrees.
        tolerance: u64,
    },
}

/// The cross-dissolve's weights, summing to at most 256.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DissolvePixel {
    weight_a: u64,
    weight_b: u64,
}

impl DissolvePixel {
    /// The weights at `phase`, quantised to 1/256 (equal samples come back exactly).
    pub(crate) fn new(phase: f32) -> Self {
        let quantised = |w: f32| (w.clamp(0.0, 1.0) * 256.0).round() as u64;
        let weight_a = quantised(1.0 - phase);
        DissolvePixel {
            weight_a,
            weight_b: quantised(phase).min(256 - weight_a),
        }
    }
}

/// A pixel rule applied where pose A is far outside (a transparent sample, code 0): what
/// only pose B shows, sampled as `tb`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OnlyB<M>(pub(crate) M);

impl<M: Mix> Mix for OnlyB<M> {
    #[inline(always)]
    fn of(&self, _ta: u64, tb: u64) -> Option<u64> {
        self.0.of_b_alone(tb)
    }

    fn wide(&self) -> Option<WideMix> {
        // Pose A's weight multiplies zero; the interior case reads A's sample, so it stays
        // pixel by pixel.
        match self.0.wide() {
            Some(WideMix::Weighted { weight_b, .. }) => Some(WideMix::Weighted {
                weight_a: 0,
                weight_b,
            }),
            _ => None,
        }
    }

    fn morph(&self) -> Option<MorphRule> {
        match self.0.morph() {
            Some(MorphRule::Both(m)) => Some(MorphRule::BAlone(m)),
            _ => None,
        }
    }
}

impl Mix for DissolvePixel {
    #[inline(always)]
    fn of(&self, ta: u64, tb: u64) -> Option<u64> {
        // Premultiplied lanes are at most 255, so the weighted sum fits every lane.
        Some(unweight(ta * self.weight_a + tb * self.weight_b))
    }

    fn wide(&self) -> Option<WideMix> {
        Some(WideMix::Weighted {
            weight_a: self.weight_a,
            weight_b: self.weight_b,
        })
    }
}

/// The morph's rule lives beside the others here, so [`super::morph`] (its arithmetic)
/// does not import the trait that names it.
impl Mix for MorphPixel {
    #[inline(always)]
    fn of(&self, ta: u64, tb: u64) -> Option<u64> {
        MorphPixel::of(self, ta, tb)
    }

    #[inline(always)]
    fn of_b_alone(&self, tb: u64) -> Option<u64> {
        MorphPixel::of_b_alone(self, tb)
    }

    /// The interior case vector kernels compute at once ([`WideMix::Interior`]), when a
    /// pixel deep inside both poses is opaque at this scale.
    fn wide(&self) -> Option<WideMix> {
        let coverage = (self.offset + self.slope * 255.0).clamp(0.0, 1.0);
        (coverage >= 1.0).then_some(WideMix::Interior {
            agree: self.s_256,
            differ: self.switch_256,
            tolerance: self.colour_tolerance,
        })
    }

    fn morph(&self) -> Option<MorphRule> {
        Some(MorphRule::Both(*self))
    }
}
