//! Pixel buffers and picture files: the one place pictures enter and leave the program.
//!
//! Every picture inside the pipeline is a [`Pixmap`]: premultiplied RGBA8, row-major, so
//! compositing is one multiply-add per channel and bilinear sampling never bleeds the colour
//! of transparent pixels. Files are decoded by [`load`] with limits on their declared size,
//! so a header claiming 50000 x 50000 pixels is an error, not an out-of-memory kill.

mod animation;
mod draw;
mod load;
mod neighbours;
mod pixmap;
mod png_chunks;
mod rows;
pub mod text;

pub use animation::{GifWriter, delay_cs, gif_size, quantised_frame, write_gif};
pub use draw::{draw_closed_polyline, draw_dot, draw_line};
pub use load::{
    MAX_PICTURE_FILE_BYTES, MAX_PICTURE_PIXELS, MAX_PICTURE_SIDE, decode_straight_rgba,
    load_cut_out, load_picture, load_straight_rgba, picture_size,
};
pub use neighbours::neighbours4;
pub use pixmap::Pixmap;
pub(crate) use pixmap::mul_div_255;
pub use rows::RowsMut;
