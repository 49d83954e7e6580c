//! The checkpoints compiled into the binary (the open model once per embedding: on
//! all-MiniLM-L6-v2, `consor-open.ckpt`; on all-mpnet-base-v2, `consor-open-mpnet.ckpt`) (build.rs sets the cfg when the repository
//! has them).

#[cfg(shipped_model)]
pub const BENCHMARK: Option<&[u8]> = Some(include_bytes!("../../../models/consor.ckpt"));
#[cfg(not(shipped_model))]
pub const BENCHMARK: Option<&[u8]> = None;

#[cfg(shipped_open_model)]
pub const OPEN: Option<&[u8]> = Some(include_bytes!("../../../models/consor-open.ckpt"));
#[cfg(not(shipped_open_model))]
pub const OPEN: Option<&[u8]> = None;

#[cfg(shipped_open_mpnet_model)]
pub const OPEN_MPNET: Option<&[u8]> =
    Some(include_bytes!("../../../models/consor-open-mpnet.ckpt"));
#[cfg(not(shipped_open_mpnet_model))]
pub const OPEN_MPNET: Option<&[u8]> = None;
