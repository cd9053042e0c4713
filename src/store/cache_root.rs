//! [`cache_root`]: the user's usanet cache folder, shared by the model, map and demo caches.

use std::ffi::OsString;
use std::path::PathBuf;

/// The usanet cache folder: `$XDG_CACHE_HOME/usanet` when that variable is set and not empty,
/// else `$HOME/.cache/usanet` when `HOME` is set and not empty, else `None`.
///
/// Callers add their own sub-folder (`models/…`, `maps`, `demo`).
pub fn cache_root() -> Option<PathBuf> {
    cache_root_from(std::env::var_os("XDG_CACHE_HOME"), std::env::var_os("HOME"))
}

/// [`cache_root`] from given values of `XDG_CACHE_HOME` and `HOME` (empty counts as unset).
pub fn cache_root_from(
    xdg_cache_home: Option<OsString>,
    home: Option<OsString>,
) -> Option<PathBuf> {
    let base = match xdg_cache_home.filter(|v| !v.is_empty()) {
        Some(xdg) => PathBuf::from(xdg),
        None => PathBuf::from(home.filter(|v| !v.is_empty())?).join(".cache"),
    };
    Some(base.join("usanet"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xdg_wins_then_home_then_none() {
        let s = |v: &str| Some(OsString::from(v));
        assert_eq!(
            cache_root_from(s("/x"), s("/h")),
            Some(PathBuf::from("/x/usanet"))
        );
        assert_eq!(
            cache_root_from(s(""), s("/h")),
            Some(PathBuf::from("/h/.cache/usanet"))
        );
        assert_eq!(
            cache_root_from(None, s("/h")),
            Some(PathBuf::from("/h/.cache/usanet"))
        );
        assert_eq!(cache_root_from(s(""), s("")), None);
        assert_eq!(cache_root_from(None, None), None);
    }
}
