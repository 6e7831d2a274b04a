//! saxum
