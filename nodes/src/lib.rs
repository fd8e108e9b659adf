//! The inkgraph node library: thin typed nodes over kernels.
//!
//! Each module registers its nodes into a [`Registry`] that the caller builds
//! and passes around; nothing is global.

#![forbid(unsafe_code)]

pub mod basic;
pub mod convert;
pub mod io;
pub mod previews;
pub mod register;
pub mod relief;
pub mod rigid;
pub mod synth;
pub mod timelapse;

#[cfg(test)]
mod api_tests;

use inkgraph_graph::Registry;

/// A registry with every node of the library.
pub fn registry() -> Registry {
    let mut reg = Registry::new();
    register_all(&mut reg);
    reg
}

/// Add every node of the library to `reg`.
pub fn register_all(reg: &mut Registry) {
    io::register(reg);
    basic::register(reg);
    timelapse::register(reg);
    synth::register(reg);
    relief::register(reg);
    register::register(reg);
    rigid::register(reg);
    previews::register(reg);
}
