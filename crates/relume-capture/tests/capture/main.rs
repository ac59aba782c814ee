//! relume-capture against truths it did not make: brackets written from a real probe through a
//! known camera, balls rendered into a photo, and two views of one probe. One test binary, so
//! that CI links it once.

mod balls;
mod brackets;
mod jpeg;
mod synthetic;
