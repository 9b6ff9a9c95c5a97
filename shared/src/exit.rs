//! The exit codes of the project's executables (`coordinator`, `fluid`, `solid` and the
//! slaves the tests build), in one place so that every binary, and every script or
//! supervisor reading them, agrees: [`Exit`] names the four outcomes, and an error type says
//! which side is at fault by implementing [`Classified`].

/// How a command ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// 0: done.
    Done,
    /// 1: the run failed while running (unstable flow, I/O, transport, a slave died).
    Failed,
    /// 2: bad input (arguments, spec, an existing output folder, a model that refuses the
    /// case); refused before anything ran.
    BadInput,
    /// 130 (128 + SIGINT, the shell's convention): stopped by SIGINT or SIGTERM after
    /// writing a checkpoint.
    Interrupted,
}

impl Exit {
    /// The process exit code.
    pub fn code(self) -> i32 {
        match self {
            Exit::Done => 0,
            Exit::Failed => 1,
            Exit::BadInput => 2,
            Exit::Interrupted => 130,
        }
    }

    /// [`Exit::BadInput`] when `bad_input`, else [`Exit::Failed`].
    pub fn failure(bad_input: bool) -> Exit {
        if bad_input {
            Exit::BadInput
        } else {
            Exit::Failed
        }
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(e: Exit) -> std::process::ExitCode {
        // Every code is below 256.
        std::process::ExitCode::from(e.code() as u8)
    }
}

/// Parses the command line `args` into `C`. On failure clap's message is printed (help and
/// version to stdout, errors to stderr) and the exit returned: [`Exit::Done`] after `--help`
/// or `--version`, [`Exit::BadInput`] for bad arguments.
pub fn parse_args<C, I, T>(args: I) -> Result<C, Exit>
where
    C: clap::Parser,
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    C::try_parse_from(args).map_err(|e| {
        let _ = e.print();
        if e.use_stderr() {
            Exit::BadInput
        } else {
            Exit::Done
        }
    })
}

/// An error that knows whether the user's input is at fault (exit code 2) or the run failed
/// (exit code 1).
pub trait Classified {
    /// Whether the input (arguments, spec, model choice) is at fault rather than the run.
    fn is_bad_input(&self) -> bool;

    /// The exit this error ends a command with.
    fn exit(&self) -> Exit {
        Exit::failure(self.is_bad_input())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct E(bool);
    impl Classified for E {
        fn is_bad_input(&self) -> bool {
            self.0
        }
    }

    /// The codes README.md and the binaries' docs give.
    #[test]
    fn codes() {
        let codes = [Exit::Done, Exit::Failed, Exit::BadInput, Exit::Interrupted].map(Exit::code);
        assert_eq!(codes, [0, 1, 2, 130]);
        assert_eq!(E(true).exit(), Exit::BadInput);
        assert_eq!(E(false).exit(), Exit::Failed);
    }
}
