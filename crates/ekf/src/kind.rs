//! The filter variants by name: [`FilterKind`], parsed once, at the edge.

use std::fmt;
use std::str::FromStr;

/// The filter variants, parsed from their names once, at the edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    /// The standard EKF-SLAM, Jacobians at the estimate (`ekf`, alias `standard`).
    Standard,
    /// The ideal EKF: Jacobians (and range-dependent noise) at the true state, supplied by the harness. A
    /// reference for consistency studies, not a usable filter (`ideal`).
    Ideal,
    /// The first-estimates-Jacobian EKF of Huang et al. (`fej`).
    Fej,
    /// The EKF in information form (`eif`): the same estimate, kept as `(Lambda, eta)`.
    Eif,
    /// The iterated EKF, Gauss–Newton on each correction (`iekf`).
    Iekf,
    /// The observability-constrained EKF of Huang et al., projection form (`oc`).
    Oc,
    /// UKF-SLAM, the unscented transform instead of Jacobians (`ukf`).
    Ukf,
}

impl FilterKind {
    /// Every variant, for listing in help texts.
    pub const ALL: [FilterKind; 7] = [
        FilterKind::Standard,
        FilterKind::Ideal,
        FilterKind::Fej,
        FilterKind::Eif,
        FilterKind::Iekf,
        FilterKind::Oc,
        FilterKind::Ukf,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Standard => "ekf",
            FilterKind::Ideal => "ideal",
            FilterKind::Fej => "fej",
            FilterKind::Eif => "eif",
            FilterKind::Iekf => "iekf",
            FilterKind::Oc => "oc",
            FilterKind::Ukf => "ukf",
        }
    }

    /// The spelling scenario files write (`standard` for the standard EKF, as they always have; every name and
    /// alias reads back).
    pub fn config_name(self) -> &'static str {
        match self {
            FilterKind::Standard => "standard",
            other => other.name(),
        }
    }

    /// Whether the variant associates observations without ids and manages its landmarks
    /// ([`crate::Association::Anonymous`]): the standard EKF, and the FEJ- and OC-EKF, which wrap it (their
    /// recorded points exist from a landmark's initialisation on and leave with it). [`crate::build_filter`]
    /// refuses that association for every other variant, and a scenario's validation asks this same question.
    pub fn associates_without_ids(self) -> bool {
        matches!(
            self,
            FilterKind::Standard | FilterKind::Fej | FilterKind::Oc
        )
    }

    /// Other names a variant is known by.
    fn aliases(self) -> &'static [&'static str] {
        match self {
            FilterKind::Standard => &["standard"],
            _ => &[],
        }
    }
}

impl fmt::Display for FilterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A filter name that is not one of [`FilterKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown filter {given:?}; known filters: {}", known_names())]
pub struct ParseFilterKindError {
    pub given: String,
}

fn known_names() -> String {
    FilterKind::ALL
        .iter()
        .map(|k| k.name())
        .collect::<Vec<_>>()
        .join(", ")
}

impl FromStr for FilterKind {
    type Err = ParseFilterKindError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FilterKind::ALL
            .into_iter()
            .find(|k| k.name() == s || k.aliases().contains(&s))
            .ok_or_else(|| ParseFilterKindError { given: s.into() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_parse_from_their_names() {
        for kind in FilterKind::ALL {
            assert_eq!(kind.to_string().parse::<FilterKind>(), Ok(kind));
        }
        assert_eq!("standard".parse::<FilterKind>(), Ok(FilterKind::Standard));
        let err = "kalman".parse::<FilterKind>().unwrap_err();
        assert!(
            err.to_string()
                .contains("ekf, ideal, fej, eif, iekf, oc, ukf"),
            "{err}"
        );
    }

    #[test]
    fn the_standard_fej_and_oc_filters_associate_without_ids() {
        let without_ids: Vec<FilterKind> = (FilterKind::ALL.into_iter())
            .filter(|k| k.associates_without_ids())
            .collect();
        assert_eq!(
            without_ids,
            [FilterKind::Standard, FilterKind::Fej, FilterKind::Oc]
        );
    }
}
