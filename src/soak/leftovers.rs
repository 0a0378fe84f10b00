//! What a finished campaign left behind: the files of its run id in `/dev/shm`, its iceoryx2
//! root directory and its owner file. A campaign that ended, however it ended, must leave none.

use std::path::PathBuf;

/// Files of run `run_id` left behind: its `/dev/shm` entries, its iceoryx2 root directory (and
/// what it holds) and its owner file.
pub fn leftovers(run_id: u64) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let prefix = rigloop_runtime::prefix_for(run_id);
    if let Ok(d) = std::fs::read_dir("/dev/shm") {
        out.extend(d.flatten().filter(|e| e.file_name().to_string_lossy().starts_with(&prefix)).map(|e| e.path()));
    }
    let root = rigloop_runtime::root_dir_for(run_id);
    if root.exists() {
        let mut stack = vec![root.clone()];
        while let Some(p) = stack.pop() {
            if let Ok(d) = std::fs::read_dir(&p) {
                stack.extend(d.flatten().map(|e| e.path()));
            }
            out.push(p);
        }
    }
    let owner = rigloop_runtime::owner::owner_file_for(run_id);
    if owner.exists() {
        out.push(owner);
    }
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leftovers_are_found_by_run_id() {
        let id = 0x7e57_0000_0000_0000 | u64::from(std::process::id());
        assert!(leftovers(id).is_empty());
        // the run's iceoryx2 root directory and a file in it: always creatable (unlike /dev/shm,
        // which a sandbox may lack), so the positive half always runs
        let root = rigloop_runtime::root_dir_for(id);
        std::fs::create_dir_all(&root).expect("create the run's root directory");
        let inside = root.join("soaktest");
        std::fs::write(&inside, b"x").expect("write into the run's root directory");
        let found = leftovers(id);
        let _ = std::fs::remove_dir_all(&root);
        assert_eq!(found, vec![root.clone(), inside]);
        assert!(leftovers(id).is_empty());
        // another run id's files are not this run's
        let other = id ^ 1;
        let shm = PathBuf::from(format!("/dev/shm/{}soaktest", rigloop_runtime::prefix_for(other)));
        if std::fs::write(&shm, b"x").is_ok() {
            let found = leftovers(id);
            let found_other = leftovers(other);
            let _ = std::fs::remove_file(&shm);
            assert!(found.is_empty(), "{found:?}");
            assert_eq!(found_other, vec![shm]);
        }
    }
}
