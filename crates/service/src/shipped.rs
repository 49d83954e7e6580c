//! The checkpoints compiled into the binary (build.rs sets the cfg when the repository
//! has them).

#[cfg(shipped_model)]
pub const BENCHMARK: Option<&[u8]> = Some(include_bytes!("../../../models/consor.ckpt"));
#[cfg(not(shipped_model))]
pub const BENCHMARK: Option<&[u8]> = None;

#[cfg(shipped_open_model)]
pub const OPEN: Option<&[u8]> = Some(include_bytes!("../../../models/consor-open.ckpt"));
#[cfg(not(shipped_open_model))]
pub const OPEN: Option<&[u8]> = None;
