//! The browser app's entry point; everything else is in the library
//! (`src/lib.rs`), where the browser tests (`tests/browser.rs`) reach it.

fn main() {
    mapit_web::start();
}
