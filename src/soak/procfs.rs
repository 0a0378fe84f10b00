//! Reading a process's resident memory and open files from Linux's `/proc`, and finding the
//! pipeline processes of a campaign as the children of its `rigloop run`. Every function copes
//! with a process that exits while it is read (it simply returns `None` or leaves it out).

use std::path::Path;

/// What `/proc` says about one process at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcSample {
    /// Process id.
    pub pid: i32,
    /// Resident memory now (`VmRSS`), KiB.
    pub rss_kib: u64,
    /// The largest resident memory of the process so far (`VmHWM`), KiB.
    pub hwm_kib: u64,
    /// Entries of `/proc/<pid>/fd`.
    pub open_files: u64,
}

/// The value in kB of the `/proc/<pid>/status` line `key:` (e.g. `VmRSS`).
pub fn status_kib(status: &str, key: &str) -> Option<u64> {
    status.lines().find_map(|l| {
        let rest = l.strip_prefix(key)?.strip_prefix(':')?;
        rest.trim().trim_end_matches("kB").trim().parse().ok()
    })
}

/// Samples process `pid`; `None` when it is gone (or is a zombie without memory).
pub fn sample(pid: i32) -> Option<ProcSample> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let rss_kib = status_kib(&status, "VmRSS")?;
    let hwm_kib = status_kib(&status, "VmHWM").unwrap_or(rss_kib);
    let open_files = std::fs::read_dir(format!("/proc/{pid}/fd")).map(|d| d.count() as u64).unwrap_or(0);
    Some(ProcSample { pid, rss_kib, hwm_kib, open_files })
}

/// The file name of a process's executable as started (`argv[0]`'s last component), e.g.
/// `rigloop-plant`. (`comm` would cut names at 15 bytes.)
pub fn program_name(pid: i32) -> Option<String> {
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    let argv0 = cmdline.split(|&b| b == 0).next()?;
    let name = Path::new(std::str::from_utf8(argv0).ok()?).file_name()?.to_str()?.to_string();
    (!name.is_empty()).then_some(name)
}

/// The direct children of `pid`, from `/proc/<pid>/task/*/children` (every thread's).
pub fn children(pid: i32) -> Vec<i32> {
    let mut out = Vec::new();
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return out;
    };
    for task in tasks.flatten() {
        if let Ok(text) = std::fs::read_to_string(task.path().join("children")) {
            out.extend(text.split_whitespace().filter_map(|s| s.parse::<i32>().ok()));
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_status_lines() {
        let s = "Name:\tx\nVmHWM:\t   2048 kB\nVmRSS:\t    1024 kB\n";
        assert_eq!(status_kib(s, "VmRSS"), Some(1024));
        assert_eq!(status_kib(s, "VmHWM"), Some(2048));
        assert_eq!(status_kib(s, "VmSwap"), None);
    }

    #[test]
    fn samples_this_process() {
        let me = std::process::id() as i32;
        let s = sample(me).expect("own /proc entry");
        assert!(s.rss_kib > 0 && s.hwm_kib >= s.rss_kib && s.open_files >= 3, "{s:?}");
        assert!(program_name(me).is_some());
        let child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
        let found = children(me).contains(&(child.id() as i32));
        let mut child = child;
        let _ = child.kill();
        let _ = child.wait();
        assert!(found);
        assert_eq!(sample(i32::MAX), None);
    }
}
