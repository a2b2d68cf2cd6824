//! The SIS field.
