//! How chatty a command should be: the global `-q`/`-v` flags, handed to
//! every subcommand (its own module, so the subcommands need nothing from
//! `main.rs`).

/// How chatty a command should be.
#[derive(Clone, Copy, Debug)]
pub struct Verbosity {
    /// No progress bars or summaries.
    pub quiet: bool,
    /// Extra detail level.
    pub verbose: u8,
}
