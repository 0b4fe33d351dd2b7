//! Gives the C library the soname `libpardiso.so`: IPOPT 3.11 always asks the dynamic loader
//! for that name, and the loader answers with an already loaded object of that soname, so
//! loading this library by its path first (dcm-nlp does) makes IPOPT use it.

fn main() {
    println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libpardiso.so");
}
