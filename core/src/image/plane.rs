//! A reusable single-channel raster owned by the recogniser's scratch space.

use alloc::vec::Vec;

/// A `width × height` grid of `T`, row-major, no padding. Resizing keeps the allocation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plane<T> {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` values.
    pub data: Vec<T>,
}

impl<T: Copy> Plane<T> {
    /// Resizes to `width × height` and fills with `value`, reusing the allocation.
    pub fn reset(&mut self, width: usize, height: usize, value: T) {
        self.width = width;
        self.height = height;
        self.data.clear();
        self.data.resize(width * height, value);
    }

    /// The value at (x, y), `None` outside.
    #[must_use]
    pub fn get(&self, x: isize, y: isize) -> Option<T> {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return None;
        }
        self.data.get(y as usize * self.width + x as usize).copied()
    }

    /// Sets (x, y) when inside; ignores writes outside.
    pub fn set(&mut self, x: usize, y: usize, value: T) {
        if x < self.width {
            if let Some(v) = self.data.get_mut(y * self.width + x) {
                *v = value;
            }
        }
    }
}
