//! LINEMOD template matching on colour gradients.
