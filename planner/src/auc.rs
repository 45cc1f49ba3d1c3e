//! Task performance (DESIGN step 6; paper, Sec. V-A): the area under the ROC curve, binary for
//! the warning task and one-vs-one macro for the three plan classes (Hand & Till 2001), the
//! same numbers as scikit-learn's `roc_auc_score(y, s)` and
//! `roc_auc_score(y, S, multi_class="ovo")`; ROC curve points to draw.
//!
//! The binary AUC is the Mann-Whitney statistic: the share of (positive, negative) pairs in
//! which the positive scores higher, a tie counting 1/2. This equals the trapezoidal area under
//! the ROC curve (scikit-learn's computation), ties included. It is computed from integer pair
//! counts with one final division. An AUC whose class has no sample is undefined: it is a
//! [`Error::MissingClass`], never NaN.

use serde::Serialize;

use crate::error::{Error, Result};

/// Rejects mismatched lengths and non-finite scores.
fn check_scores(labels: usize, scores: usize, finite: impl Iterator<Item = bool>) -> Result<()> {
    if labels != scores {
        return Err(Error::LengthMismatch { labels, scores });
    }
    match finite.enumerate().find(|(_, ok)| !ok) {
        Some((index, _)) => Err(Error::NonFiniteScore { index }),
        None => Ok(()),
    }
}

/// One distinct score with its number of positives and negatives.
type TieGroup = (f64, u64, u64);

/// (score, is positive) pairs grouped by equal score, ascending: (positives, negatives) per
/// distinct score, with the score.
fn tie_groups(pairs: &mut [(f64, bool)]) -> Vec<TieGroup> {
    // Unstable: pairs of one score (by the total order: the same bits) count alike in any order.
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut groups: Vec<TieGroup> = Vec::new();
    for &(s, positive) in pairs.iter() {
        match groups.last_mut() {
            Some(g) if g.0 == s => {
                if positive {
                    g.1 += 1
                } else {
                    g.2 += 1
                }
            }
            _ => groups.push((s, u64::from(positive), u64::from(!positive))),
        }
    }
    groups
}

/// [`tie_groups`] with the totals of positives and negatives; errors when either is zero
/// ([`Error::MissingClass`]: class 1 for no positive, 0 for no negative).
fn counted_tie_groups(pairs: &mut [(f64, bool)]) -> Result<(Vec<TieGroup>, u64, u64)> {
    let groups = tie_groups(pairs);
    let positives: u64 = groups.iter().map(|g| g.1).sum();
    let negatives: u64 = groups.iter().map(|g| g.2).sum();
    if positives == 0 {
        return Err(Error::MissingClass { class: 1 });
    }
    if negatives == 0 {
        return Err(Error::MissingClass { class: 0 });
    }
    Ok((groups, positives, negatives))
}

/// Mann-Whitney AUC of already checked (score, is positive) pairs.
fn auc_of_pairs(pairs: &mut [(f64, bool)]) -> Result<f64> {
    let (groups, positives, negatives) = counted_tie_groups(pairs)?;
    // Twice the number of wins: 2 per (positive, lower negative) pair, 1 per tie.
    let (mut twice_wins, mut negatives_below) = (0u128, 0u128);
    for &(_, p, n) in &groups {
        twice_wins += 2 * u128::from(p) * negatives_below + u128::from(p) * u128::from(n);
        negatives_below += u128::from(n);
    }
    Ok(twice_wins as f64 / (2 * u128::from(positives) * u128::from(negatives)) as f64)
}

/// The binary AUC-ROC of `scores` for `labels` (true = positive), ties counted 1/2. Errors
/// when the lengths differ, a score is not finite, or one label value is absent
/// ([`Error::MissingClass`]: class 1 for no positive, 0 for no negative).
pub fn binary_auc(labels: &[bool], scores: &[f64]) -> Result<f64> {
    check_scores(
        labels.len(),
        scores.len(),
        scores.iter().map(|s| s.is_finite()),
    )?;
    let mut pairs: Vec<(f64, bool)> = scores.iter().copied().zip(labels.iter().copied()).collect();
    auc_of_pairs(&mut pairs)
}

/// Checks multi-class inputs: lengths, finite scores, labels in range.
fn check_multiclass<const N: usize>(labels: &[usize], scores: &[[f64; N]]) -> Result<()> {
    check_scores(
        labels.len(),
        scores.len(),
        scores.iter().map(|r| r.iter().all(|s| s.is_finite())),
    )?;
    match labels.iter().enumerate().find(|(_, l)| **l >= N) {
        Some((index, &label)) => Err(Error::LabelOutOfRange {
            index,
            label,
            classes: N,
        }),
        None => Ok(()),
    }
}

/// How many samples each class has. Errors when a label is `>= N`.
pub fn class_counts<const N: usize>(labels: &[usize]) -> Result<[usize; N]> {
    let mut counts = [0; N];
    for (index, &label) in labels.iter().enumerate() {
        *counts.get_mut(label).ok_or(Error::LabelOutOfRange {
            index,
            label,
            classes: N,
        })? += 1;
    }
    Ok(counts)
}

/// Errors with the first class that has no sample.
fn require_all_classes<const N: usize>(labels: &[usize]) -> Result<()> {
    match class_counts::<N>(labels)?.iter().position(|&c| c == 0) {
        Some(class) => Err(Error::MissingClass { class }),
        None => Ok(()),
    }
}

/// The one-vs-one macro AUC-ROC (Hand & Till 2001) of score rows `scores` (one per sample,
/// column c = the score of class c, e.g. the softmax over plan utilities) for class labels in
/// `0..N`: for each pair of classes a < b, restricted to the samples of class a or b, the mean
/// of the binary AUC of "is a" scored by column a and of "is b" scored by column b; then the
/// mean over the N (N - 1) / 2 pairs. Equals scikit-learn's `roc_auc_score(y, S,
/// multi_class="ovo")` (whose default average is macro). Errors when N < 2, lengths differ, a
/// score is not finite, a label is out of range, or a class has no sample
/// ([`Error::MissingClass`]).
pub fn ovo_macro_auc<const N: usize>(labels: &[usize], scores: &[[f64; N]]) -> Result<f64> {
    if N < 2 {
        return Err(Error::TooFewClasses { classes: N });
    }
    check_multiclass(labels, scores)?;
    require_all_classes::<N>(labels)?;
    let mut total = 0.0;
    let mut pairs = 0usize;
    for a in 0..N {
        for b in a + 1..N {
            let in_pair = || {
                labels
                    .iter()
                    .zip(scores)
                    .filter(|(l, _)| **l == a || **l == b)
            };
            let mut by_a: Vec<(f64, bool)> = in_pair().map(|(&l, r)| (r[a], l == a)).collect();
            let mut by_b: Vec<(f64, bool)> = in_pair().map(|(&l, r)| (r[b], l == b)).collect();
            total += (auc_of_pairs(&mut by_a)? + auc_of_pairs(&mut by_b)?) / 2.0;
            pairs += 1;
        }
    }
    Ok(total / pairs as f64)
}

/// The one-vs-rest AUC-ROC of each class: binary AUC of "is class c" scored by column c, over
/// all samples (scikit-learn's `roc_auc_score(y, S, multi_class="ovr", average=None)`).
/// Errors as [`ovo_macro_auc`].
pub fn ovr_auc<const N: usize>(labels: &[usize], scores: &[[f64; N]]) -> Result<[f64; N]> {
    check_multiclass(labels, scores)?;
    require_all_classes::<N>(labels)?;
    let mut out = [0.0; N];
    for (c, auc) in out.iter_mut().enumerate() {
        let mut pairs: Vec<(f64, bool)> = labels
            .iter()
            .zip(scores)
            .map(|(&l, r)| (r[c], l == c))
            .collect();
        *auc = auc_of_pairs(&mut pairs)?;
    }
    Ok(out)
}

/// One point of an ROC curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RocPoint {
    /// Samples with a score >= this count as positive (`+inf` for the first point, (0, 0);
    /// it serialises to JSON as null).
    pub threshold: f64,
    /// False-positive rate (fall-out) at the threshold.
    pub fpr: f64,
    /// True-positive rate (recall) at the threshold.
    pub tpr: f64,
}

/// The ROC curve of `scores` for `labels`: (0, 0) at threshold `+inf`, then one point per
/// distinct score, descending, ending at (1, 1); scikit-learn's `roc_curve(y, s,
/// drop_intermediate=False)`. Its trapezoidal area is [`binary_auc`]. Errors as [`binary_auc`].
pub fn roc_curve(labels: &[bool], scores: &[f64]) -> Result<Vec<RocPoint>> {
    check_scores(
        labels.len(),
        scores.len(),
        scores.iter().map(|s| s.is_finite()),
    )?;
    let mut pairs: Vec<(f64, bool)> = scores.iter().copied().zip(labels.iter().copied()).collect();
    roc_of_pairs(&mut pairs)
}

fn roc_of_pairs(pairs: &mut [(f64, bool)]) -> Result<Vec<RocPoint>> {
    let (groups, positives, negatives) = counted_tie_groups(pairs)?;
    let mut out = Vec::with_capacity(groups.len() + 1);
    out.push(RocPoint {
        threshold: f64::INFINITY,
        fpr: 0.0,
        tpr: 0.0,
    });
    let (mut tp, mut fp) = (0u64, 0u64);
    for &(threshold, p, n) in groups.iter().rev() {
        tp += p;
        fp += n;
        out.push(RocPoint {
            threshold,
            fpr: fp as f64 / negatives as f64,
            tpr: tp as f64 / positives as f64,
        });
    }
    Ok(out)
}

/// The one-vs-rest ROC curve of each class ("is class c" scored by column c, see
/// [`roc_curve`]). Errors as [`ovo_macro_auc`].
pub fn ovr_roc_curves<const N: usize>(
    labels: &[usize],
    scores: &[[f64; N]],
) -> Result<Vec<Vec<RocPoint>>> {
    check_multiclass(labels, scores)?;
    require_all_classes::<N>(labels)?;
    (0..N)
        .map(|c| {
            let mut pairs: Vec<(f64, bool)> = labels
                .iter()
                .zip(scores)
                .map(|(&l, r)| (r[c], l == c))
                .collect();
            roc_of_pairs(&mut pairs)
        })
        .collect()
}

/// Average precision of `scores` for `labels` (true = positive): the precision at each distinct
/// score, descending, weighted by the recall it adds, `sum_n (R_n - R_{n-1}) P_n`; scikit-learn's
/// `average_precision_score(y, s)`. Unlike the AUC-ROC it depends on the share of positives
/// (a random score gets about that share). Errors when the lengths differ, a score is not
/// finite, or there is no positive ([`Error::MissingClass`] for class 1); without negatives it
/// is 1.
pub fn average_precision(labels: &[bool], scores: &[f64]) -> Result<f64> {
    check_scores(
        labels.len(),
        scores.len(),
        scores.iter().map(|s| s.is_finite()),
    )?;
    let mut pairs: Vec<(f64, bool)> = scores.iter().copied().zip(labels.iter().copied()).collect();
    let groups = tie_groups(&mut pairs);
    let positives: u64 = groups.iter().map(|g| g.1).sum();
    if positives == 0 {
        return Err(Error::MissingClass { class: 1 });
    }
    let (mut tp, mut fp, mut ap) = (0u64, 0u64, 0.0);
    for &(_, p, n) in groups.iter().rev() {
        tp += p;
        fp += n;
        ap += p as f64 / positives as f64 * (tp as f64 / (tp + fp) as f64);
    }
    Ok(ap)
}

/// The trapezoidal area under ROC points, in order.
pub fn area_under(points: &[RocPoint]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1].fpr - w[0].fpr) * (w[1].tpr + w[0].tpr) / 2.0)
        .sum()
}

#[cfg(test)]
mod tests {
    //! Expected values from scikit-learn 1.9.1 (numpy 2.4.6, Python 3.11.7), installed with
    //! `pip install scikit-learn numpy` and run as `python3 gen.py`, gen.py being:
    //!
    //! ```text
    //! import numpy as np
    //! from sklearn.metrics import roc_auc_score, roc_curve
    //! def sm(u):
    //!     u = np.asarray(u, float); e = np.exp(u - u.max()); return e / e.sum()
    //! a = sm([0.0, 1.0, 2.0]); b = sm([0.0, 0.5, 0.0]); c = sm([3.0, 0.0, 1.0]); d = sm([0.0, 0.0, 0.0])
    //! p = lambda r, i: [r[i[0]], r[i[1]], r[i[2]]]
    //! rows = [a, p(a,[2,1,0]), p(a,[0,2,1]), a, b, b, c, d, d, p(c,[1,0,2]), p(b,[1,0,2]), a, c,
    //!         p(a,[1,2,0]), d, b]
    //! y = [2, 0, 1, 1, 1, 0, 0, 2, 1, 1, 0, 2, 0, 1, 2, 1]
    //! S = np.array(rows, float)
    //! for r in S: print("[" + ", ".join(repr(float(v)) for v in r) + "],")
    //! print("ovo", repr(float(roc_auc_score(y, S, multi_class="ovo"))))
    //! print("ovr", [repr(float(v)) for v in roc_auc_score(y, S, multi_class="ovr", average=None)])
    //! T = np.array([[0.2,0.3,0.5],[0.5,0.3,0.2],[0.3,0.3,0.4],[0.2,0.3,0.5],[0.4,0.4,0.2],
    //!               [0.1,0.6,0.3],[0.3,0.3,0.4],[0.6,0.2,0.2],[0.2,0.2,0.6],[0.4,0.4,0.2],
    //!               [0.3,0.4,0.3],[0.5,0.3,0.2]])
    //! z = [2, 0, 2, 1, 0, 1, 1, 0, 2, 1, 1, 2]
    //! print("ovo2", repr(float(roc_auc_score(z, T, multi_class="ovo"))))
    //! yb = [1, 0, 1, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 1]
    //! sb = [0.9, 0.9, 0.7, 0.5, 0.5, 0.5, 0.3, 0.3, 0.8, 0.1, 0.7, 0.5, 0.2, 0.1]
    //! print("bin", repr(float(roc_auc_score(yb, sb))))
    //! f, t, th = roc_curve(yb, sb, drop_intermediate=False)
    //! print("fpr", [repr(float(v)) for v in f]); print("tpr", [repr(float(v)) for v in t])
    //! print("th", list(th))
    //! ```
    //!
    //! The score rows below are the printed softmax rows (equal rows repeat the same f64s, and
    //! permuted rows tie across samples within a column).

    use super::*;

    const SOFTMAX_ROWS: [[f64; 3]; 16] = [
        [0.09003057317038046, 0.24472847105479764, 0.6652409557748218],
        [0.6652409557748218, 0.24472847105479764, 0.09003057317038046],
        [0.09003057317038046, 0.6652409557748218, 0.24472847105479764],
        [0.09003057317038046, 0.24472847105479764, 0.6652409557748218],
        [0.274068619061197, 0.45186276187760605, 0.274068619061197],
        [0.274068619061197, 0.45186276187760605, 0.274068619061197],
        [0.8437947344813396, 0.04201006613406606, 0.1141951993845945],
        [0.3333333333333333, 0.3333333333333333, 0.3333333333333333],
        [0.3333333333333333, 0.3333333333333333, 0.3333333333333333],
        [0.04201006613406606, 0.8437947344813396, 0.1141951993845945],
        [0.45186276187760605, 0.274068619061197, 0.274068619061197],
        [0.09003057317038046, 0.24472847105479764, 0.6652409557748218],
        [0.8437947344813396, 0.04201006613406606, 0.1141951993845945],
        [0.24472847105479764, 0.6652409557748218, 0.09003057317038046],
        [0.3333333333333333, 0.3333333333333333, 0.3333333333333333],
        [0.274068619061197, 0.45186276187760605, 0.274068619061197],
    ];
    const SOFTMAX_LABELS: [usize; 16] = [2, 0, 1, 1, 1, 0, 0, 2, 1, 1, 0, 2, 0, 1, 2, 1];

    const TENTHS_ROWS: [[f64; 3]; 12] = [
        [0.2, 0.3, 0.5],
        [0.5, 0.3, 0.2],
        [0.3, 0.3, 0.4],
        [0.2, 0.3, 0.5],
        [0.4, 0.4, 0.2],
        [0.1, 0.6, 0.3],
        [0.3, 0.3, 0.4],
        [0.6, 0.2, 0.2],
        [0.2, 0.2, 0.6],
        [0.4, 0.4, 0.2],
        [0.3, 0.4, 0.3],
        [0.5, 0.3, 0.2],
    ];
    const TENTHS_LABELS: [usize; 12] = [2, 0, 2, 1, 0, 1, 1, 0, 2, 1, 1, 2];

    const BINARY_LABELS: [u8; 14] = [1, 0, 1, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 1];
    const BINARY_SCORES: [f64; 14] = [
        0.9, 0.9, 0.7, 0.5, 0.5, 0.5, 0.3, 0.3, 0.8, 0.1, 0.7, 0.5, 0.2, 0.1,
    ];

    fn binary_labels() -> Vec<bool> {
        BINARY_LABELS.iter().map(|&l| l == 1).collect()
    }

    #[test]
    fn ovo_matches_sklearn_on_softmax_rows_with_ties() {
        // sklearn: ovo 0.9047619047619048.
        let auc = ovo_macro_auc(&SOFTMAX_LABELS, &SOFTMAX_ROWS).unwrap();
        assert!((auc - 0.9047619047619048).abs() < 1e-12, "{auc}");
        // sklearn: ovr (average=None) 0.9272727272727274, 0.8650793650793651,
        // 0.9166666666666666.
        let ovr = ovr_auc(&SOFTMAX_LABELS, &SOFTMAX_ROWS).unwrap();
        let expected = [0.9272727272727274, 0.8650793650793651, 0.9166666666666666];
        for (a, b) in ovr.iter().zip(expected) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        // The one-vs-rest curves enclose the same areas.
        let curves = ovr_roc_curves(&SOFTMAX_LABELS, &SOFTMAX_ROWS).unwrap();
        for (curve, b) in curves.iter().zip(expected) {
            assert!((area_under(curve) - b).abs() < 1e-12);
        }
    }

    #[test]
    fn ovo_matches_sklearn_on_tied_tenths() {
        // sklearn: ovo2 0.8291666666666666.
        let auc = ovo_macro_auc(&TENTHS_LABELS, &TENTHS_ROWS).unwrap();
        assert!((auc - 0.8291666666666666).abs() < 1e-12, "{auc}");
    }

    #[test]
    fn binary_auc_and_roc_match_sklearn_with_ties() {
        // sklearn: bin 0.5918367346938775 (= 29 / 49: 7 positives x 7 negatives).
        let labels = binary_labels();
        let auc = binary_auc(&labels, &BINARY_SCORES).unwrap();
        assert!((auc - 0.5918367346938775).abs() < 1e-12, "{auc}");
        assert!((auc - 29.0 / 49.0).abs() < 1e-15);
        // sklearn roc_curve(drop_intermediate=False): thresholds inf, 0.9, 0.8, 0.7, 0.5, 0.3,
        // 0.2, 0.1 with these fpr and tpr.
        let fpr = [
            0.0,
            0.14285714285714285,
            0.14285714285714285,
            0.2857142857142857,
            0.5714285714285714,
            0.7142857142857143,
            0.8571428571428571,
            1.0,
        ];
        let tpr = [
            0.0,
            0.14285714285714285,
            0.2857142857142857,
            0.42857142857142855,
            0.7142857142857143,
            0.8571428571428571,
            0.8571428571428571,
            1.0,
        ];
        let thresholds = [f64::INFINITY, 0.9, 0.8, 0.7, 0.5, 0.3, 0.2, 0.1];
        let curve = roc_curve(&labels, &BINARY_SCORES).unwrap();
        assert_eq!(curve.len(), 8);
        for (i, p) in curve.iter().enumerate() {
            assert_eq!(p.threshold, thresholds[i]);
            assert!((p.fpr - fpr[i]).abs() < 1e-12 && (p.tpr - tpr[i]).abs() < 1e-12);
        }
        assert!((area_under(&curve) - auc).abs() < 1e-12);
    }

    #[test]
    fn average_precision_matches_sklearn_with_ties() {
        // sklearn's average_precision_score on the same labels and scores as the binary AUC
        // test (gen.py above: `average_precision_score(yb, sb)`): 0.5604617604617604.
        let ap = average_precision(&binary_labels(), &BINARY_SCORES).unwrap();
        assert!((ap - 0.5604617604617604).abs() < 1e-12, "{ap}");
        assert_eq!(average_precision(&[true, true], &[0.1, 0.2]).unwrap(), 1.0);
        assert_eq!(
            average_precision(&[false, false], &[0.1, 0.2]),
            Err(Error::MissingClass { class: 1 })
        );
    }

    #[test]
    fn hand_counted_binary_auc() {
        // Positives 0.5, 0.9; negatives 0.5, 0.1. Pairs: (0.5, 0.5) tie 1/2, (0.5, 0.1) win,
        // (0.9, 0.5) win, (0.9, 0.1) win: 3.5 / 4 = 0.875.
        let auc = binary_auc(&[true, true, false, false], &[0.5, 0.9, 0.5, 0.1]).unwrap();
        assert_eq!(auc, 0.875);
        // All scores equal: every pair ties, 0.5.
        assert_eq!(binary_auc(&[true, false, false], &[0.3; 3]).unwrap(), 0.5);
    }

    #[test]
    fn undefined_aucs_are_errors() {
        assert_eq!(
            binary_auc(&[true, true], &[0.1, 0.2]),
            Err(Error::MissingClass { class: 0 })
        );
        assert_eq!(
            binary_auc(&[false, false], &[0.1, 0.2]),
            Err(Error::MissingClass { class: 1 })
        );
        assert_eq!(binary_auc(&[], &[]), Err(Error::MissingClass { class: 1 }));
        assert_eq!(
            roc_curve(&[true], &[0.1]),
            Err(Error::MissingClass { class: 0 })
        );
        assert_eq!(
            binary_auc(&[true, false], &[0.1]),
            Err(Error::LengthMismatch {
                labels: 2,
                scores: 1
            })
        );
        assert_eq!(
            binary_auc(&[true, false], &[0.1, f64::NAN]),
            Err(Error::NonFiniteScore { index: 1 })
        );
        // No sample of class 1 (the rarest plan class is often empty, DESIGN "Pitfalls").
        let rows = [[0.2, 0.3, 0.5], [0.5, 0.3, 0.2], [0.1, 0.1, 0.8]];
        assert_eq!(
            ovo_macro_auc(&[0, 2, 2], &rows),
            Err(Error::MissingClass { class: 1 })
        );
        assert_eq!(
            ovr_auc(&[0, 0, 0], &rows),
            Err(Error::MissingClass { class: 1 })
        );
        assert_eq!(
            ovo_macro_auc(&[0, 3, 2], &rows),
            Err(Error::LabelOutOfRange {
                index: 1,
                label: 3,
                classes: 3
            })
        );
        assert_eq!(
            ovo_macro_auc(&[0], &[[1.0]]),
            Err(Error::TooFewClasses { classes: 1 })
        );
        assert_eq!(class_counts::<3>(&[0, 2, 2]), Ok([1, 0, 2]));
    }

    #[test]
    fn ovo_of_two_classes_is_the_binary_auc() {
        // With two classes, both halves of the pair equal the binary AUC when the columns
        // are complementary (s and 1 - s ranks reversed).
        let labels = binary_labels();
        let rows: Vec<[f64; 2]> = BINARY_SCORES.iter().map(|&s| [1.0 - s, s]).collect();
        let classes: Vec<usize> = labels.iter().map(|&l| usize::from(l)).collect();
        let ovo = ovo_macro_auc(&classes, &rows).unwrap();
        assert!((ovo - binary_auc(&labels, &BINARY_SCORES).unwrap()).abs() < 1e-12);
    }
}
