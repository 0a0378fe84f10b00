//! What crosses a rigloop process boundary: scenario types, the block protocol, file formats and
//! seed-derived randomness. Every process links this crate so that type identity matches.

pub mod ipc;
