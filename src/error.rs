//! Error kinds the command line maps to exit codes.
//!
//! Anything the user can fix (a bad file, a bad flag value) is an [`InputError`] and exits
//! with code 2; everything else is an internal failure and exits with code 1.

use std::path::{Path, PathBuf};

/// Exit code for bad input: a file or value the user can fix.
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code for an internal failure (a bug or an environment problem).
pub const EXIT_INTERNAL: i32 = 1;

/// A problem with something the user gave us, named precisely enough to fix it.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// A file could not be used; `what` says why.
    #[error("{}: {what}", path.display())]
    File {
        /// The file at fault.
        path: PathBuf,
        /// What is wrong with it.
        what: String,
    },
    /// A key inside a structured file (a scene, a retarget) is wrong.
    #[error("{}: key `{key}`: {what}", path.display())]
    Key {
        /// The file holding the key.
        path: PathBuf,
        /// The dotted key path, e.g. `characters.robot.poses`.
        key: String,
        /// What is wrong with its value.
        what: String,
    },
    /// A command-line value is wrong.
    #[error("{flag}: {what}")]
    Value {
        /// The flag or argument name, e.g. `--size`.
        flag: String,
        /// What is wrong with it.
        what: String,
    },
}

impl InputError {
    /// A problem with a whole file.
    pub fn file(path: impl AsRef<Path>, what: impl Into<String>) -> Self {
        InputError::File {
            path: path.as_ref().to_path_buf(),
            what: what.into(),
        }
    }

    /// A problem with one key of a structured file.
    pub fn key(path: impl AsRef<Path>, key: impl Into<String>, what: impl Into<String>) -> Self {
        InputError::Key {
            path: path.as_ref().to_path_buf(),
            key: key.into(),
            what: what.into(),
        }
    }

    /// A problem with a command-line value.
    pub fn value(flag: impl Into<String>, what: impl Into<String>) -> Self {
        InputError::Value {
            flag: flag.into(),
            what: what.into(),
        }
    }
}

/// The exit code for an error chain: 2 when any cause is an [`InputError`], else 1.
pub fn exit_code_for(err: &anyhow::Error) -> i32 {
    if err
        .chain()
        .any(|e| e.downcast_ref::<InputError>().is_some())
    {
        EXIT_BAD_INPUT
    } else {
        EXIT_INTERNAL
    }
}
