//! The `coordinator` executable: a thin command line over the `coordinator` library.
fn main() {
    eprintln!("coordinator: not yet implemented");
    std::process::exit(2);
}
