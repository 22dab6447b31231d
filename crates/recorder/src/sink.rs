//! Where a recording goes, and the file-system checks made before anything is started.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use crate::RecorderError;

/// The destination of a recording, as `--spawn`, `--connect [URL]` and `--save FILE.rrd` choose it.
#[derive(Clone, Debug, PartialEq)]
pub enum Sink {
    /// Start a `rerun` viewer from PATH and stream to it.
    Spawn,
    /// Stream over gRPC to a running viewer; `None` is the local default (`rerun+http://127.0.0.1:9876/proxy`).
    Connect(Option<String>),
    /// Write an `.rrd` file, atomically: complete or absent.
    Save(PathBuf),
}

/// The name of the viewer executable `spawn` looks for.
const VIEWER: &str = "rerun";

/// The first `rerun` executable in the directories of a PATH-like value, if any.
///
/// Pure in its argument so that tests need not touch the process environment.
pub fn find_viewer(path_var: &OsStr) -> Option<PathBuf> {
    let name = format!("{VIEWER}{}", std::env::consts::EXE_SUFFIX);
    std::env::split_paths(path_var)
        .map(|dir| dir.join(&name))
        .find(|candidate| is_executable(candidate))
}

#[cfg(unix)]
fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt as _;
    path.metadata()
        .is_ok_and(|meta| meta.is_file() && meta.permissions().mode() & 0o111 != 0)
}

#[cfg(not(unix))]
fn is_executable(path: &Path) -> bool {
    path.is_file()
}

/// The temporary name a `Save` recording is written under, beside the final path: `NAME.PID.partial`, so that two
/// processes saving to one path never write into one file (the last rename wins, and each file is whole).
pub fn partial_path(path: &Path) -> Result<PathBuf, RecorderError> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Err(RecorderError::NotARegularFile {
            path: path.to_owned(),
        });
    }
    let name = path
        .file_name()
        .ok_or_else(|| RecorderError::InvalidSavePath {
            path: path.to_owned(),
        })?;
    let mut partial = name.to_owned();
    partial.push(format!(".{}.partial", std::process::id()));
    Ok(path.with_file_name(partial))
}

/// The viewer URL `--connect` uses without one: Rerun's local gRPC proxy.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// The `host:port` of a Rerun viewer URL (`rerun+http://host:port/proxy`, `rerun://…`, `http://…`); the port
/// defaults to Rerun's 9876.
pub fn viewer_address(url: &str) -> Option<String> {
    let rest = url.split_once("://").map_or(url, |(_, r)| r);
    let authority = rest.split('/').next().filter(|a| !a.is_empty())?;
    let has_port = authority
        .rsplit_once(':')
        .is_some_and(|(_, p)| p.parse::<u16>().is_ok() && !authority.ends_with(']'));
    Some(if has_port {
        authority.to_string()
    } else {
        format!("{authority}:9876")
    })
}

/// Whether something accepts TCP connections at the viewer URL, within `timeout`: Rerun's gRPC client would
/// otherwise buffer and retry silently, and a run "connected" to no viewer would hang or fail only at the end.
pub fn probe_viewer(url: &str, timeout: std::time::Duration) -> Result<(), String> {
    use std::net::ToSocketAddrs;
    let address = viewer_address(url).ok_or_else(|| "the URL names no host".to_string())?;
    let addrs: Vec<_> = address
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {address}: {e}"))?
        .collect();
    let mut last = format!("{address} resolves to no address");
    for a in addrs {
        match std::net::TcpStream::connect_timeout(&a, timeout) {
            Ok(_) => return Ok(()),
            Err(e) => last = format!("{a}: {e}"),
        }
    }
    Err(last)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fake_viewer(dir: &Path, mode: u32) -> PathBuf {
        let path = dir.join(format!("{VIEWER}{}", std::env::consts::EXE_SUFFIX));
        std::fs::write(&path, "#!/bin/sh\n").expect("write fake viewer");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).expect("chmod");
        }
        #[cfg(not(unix))]
        let _ = mode;
        path
    }

    #[test]
    fn finds_the_first_viewer_on_the_path() {
        let empty = tempfile::tempdir().expect("tempdir");
        let first = tempfile::tempdir().expect("tempdir");
        let second = tempfile::tempdir().expect("tempdir");
        let expected = fake_viewer(first.path(), 0o755);
        fake_viewer(second.path(), 0o755);
        let path_var =
            std::env::join_paths([empty.path(), first.path(), second.path()]).expect("join paths");
        assert_eq!(find_viewer(&path_var), Some(expected));
    }

    #[test]
    fn no_viewer_on_an_empty_or_viewerless_path() {
        assert_eq!(find_viewer(OsStr::new("")), None);
        let empty = tempfile::tempdir().expect("tempdir");
        let path_var = std::env::join_paths([empty.path()]).expect("join paths");
        assert_eq!(find_viewer(&path_var), None);
    }

    #[cfg(unix)]
    #[test]
    fn a_non_executable_file_is_not_a_viewer() {
        let dir = tempfile::tempdir().expect("tempdir");
        fake_viewer(dir.path(), 0o644);
        let path_var = std::env::join_paths([dir.path()]).expect("join paths");
        assert_eq!(find_viewer(&path_var), None);
    }

    #[test]
    fn partial_path_is_beside_the_target() {
        let partial = partial_path(Path::new("out/run.rrd")).expect("has a file name");
        let pid = std::process::id();
        assert_eq!(partial, Path::new(&format!("out/run.rrd.{pid}.partial")));
        assert!(matches!(
            partial_path(Path::new("/")),
            Err(RecorderError::NotARegularFile { .. })
        ));
        assert!(matches!(
            partial_path(Path::new("")),
            Err(RecorderError::InvalidSavePath { .. })
        ));
        // Regression: `--save /dev/full` (as root) replaced the device node with a regular file.
        #[cfg(unix)]
        assert!(matches!(
            partial_path(Path::new("/dev/null")),
            Err(RecorderError::NotARegularFile { .. })
        ));
    }
}
