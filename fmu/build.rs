//! Links the FMU library with `-z nodelete`: importers such as FMPy `dlclose` the library, and
//! unloading Rust code whose thread-local destructors may still be registered is unsound.

fn main() {
    println!("cargo:rustc-cdylib-link-arg=-Wl,-z,nodelete");
}
