//! Nothing to compile: this package only pins the Ipopt sources (see `Cargo.toml`).
