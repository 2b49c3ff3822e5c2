//! Ink: the dark opaque pixels of an outline or of the occlusion line where one limb is
//! drawn over another. The part mask leaves it out, the pelvis search stops at it and the
//! occlusion votes count it along a bone; one module holds the definition so those read it
//! without importing each other (it lived in `bind`, which closed a circle with `join`).

/// Ink is darker than this (straight luminance, 0-255): an outline or an occlusion line.
const INK_LUMA: f32 = 45.0;

/// Whether a premultiplied pixel is ink: opaque and dark.
pub fn is_ink(px: &[u8]) -> bool {
    px[3] >= 128 && luma(px) < INK_LUMA
}

/// Straight luminance of a premultiplied pixel.
fn luma(px: &[u8]) -> f32 {
    let a = px[3] as f32 / 255.0;
    (0.299 * px[0] as f32 + 0.587 * px[1] as f32 + 0.114 * px[2] as f32) / a.max(1e-3)
}
