//! Centerline reading and lesion grading on trees built here with a known answer: a tapered
//! branch carrying a cosine lesion of known %DS and length (the grading must recover them: the
//! analytic answer), and one bad CSV per error.

use super::centerline::{parse_csv, Branch, Centerline, CenterlineError, Sample};
use super::grading::{grade, grade_branch, GradingOptions};
use crate::units::MM_M;

/// A straight branch along z from `z0` [mm], radius tapering linearly from `r0` to `r1` [mm]
/// over `len` [mm], sampled every `ds` [mm], with cosine lesions (centre, length [mm], DS).
fn branch(
    id: u32,
    parent: Option<u32>,
    len: f64,
    (r0, r1): (f64, f64),
    lesions: &[(f64, f64, f64)],
    step: f64,
    noise: f64,
) -> Branch {
    let n = (len / step).round() as usize;
    let mut seed = 0x2545_f491_4f6c_dd1d_u64 ^ u64::from(id);
    let mut uniform = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let samples = (0..=n)
        .map(|k| {
            let s = len * k as f64 / n as f64;
            let mut r = r0 + (r1 - r0) * s / len;
            for &(c, l, d) in lesions {
                if (s - c).abs() <= 0.5 * l {
                    r *= 1.0 - d * 0.5 * (1.0 + (2.0 * std::f64::consts::PI * (s - c) / l).cos());
                }
            }
            r *= 1.0 + noise * 3.46 * uniform();
            Sample {
                s: s * MM_M,
                x: [0.0, 0.0, s * MM_M],
                r: r * MM_M,
            }
        })
        .collect();
    Branch {
        id,
        parent,
        samples,
    }
}

/// A 50 % DS cosine lesion 12 mm long at 25 mm on a 60 mm branch tapering 1.75 → 1.40 mm:
/// %DS within 0.5 %, %AS = 1 − (1 − DS)², the MLD at 25 mm (one sample), the reference on the
/// taper within 0.5 %, and the length within 1 mm (the ends are where the lumen comes back
/// within 0.5 % of the reference: 0.936 of a cosine's length). Nothing else is found.
#[test]
fn a_cosine_lesion_is_graded_as_built() {
    let b = branch(0, None, 60.0, (1.75, 1.40), &[(25.0, 12.0, 0.5)], 0.1, 0.0);
    let (rf, lesions) = grade_branch(&b, &GradingOptions::default());
    assert!((rf.a / MM_M - 1.75).abs() < 0.005 * 1.75, "{rf:?}");
    assert!((rf.b + 0.35 / 60.0).abs() < 1e-4, "{rf:?}");
    assert_eq!(lesions.len(), 1, "{lesions:?}");
    let l = lesions[0];
    eprintln!(
        "built 50 % DS, 12 mm: found {:.2} % DS, {:.2} % AS, {:.2} mm, MLD at {:.1} mm",
        100.0 * l.ds,
        100.0 * l.area_stenosis,
        l.length() / MM_M,
        l.s_mld / MM_M
    );
    assert!((l.ds - 0.5).abs() < 0.005, "{l:?}");
    assert!((l.area_stenosis - 0.75).abs() < 0.01);
    assert!((l.s_mld / MM_M - 25.0).abs() < 0.11);
    let rd = 2.0 * (1.75 - 0.35 * 25.0 / 60.0);
    assert!((l.reference_diameter / MM_M / rd - 1.0).abs() < 0.005);
    assert!(
        (l.length() / MM_M - 12.0).abs() < 1.0,
        "{}",
        l.length() / MM_M
    );
    assert!(l.s_start < l.s_mld && l.s_mld < l.s_end);
}

/// Two lesions (70 % and 30 % DS) on one branch and a healthy side branch, with 1 % (rms)
/// radius noise: both lesions found, proximal first, %DS within 2 %; none on the side branch; a
/// 15 % narrowing is below the default 20 % and not reported.
#[test]
fn two_lesions_and_a_healthy_branch_with_noise() {
    let main = branch(
        0,
        None,
        80.0,
        (1.8, 1.3),
        &[(20.0, 10.0, 0.7), (55.0, 8.0, 0.3), (70.0, 6.0, 0.15)],
        0.2,
        0.01,
    );
    let side = branch(1, Some(0), 40.0, (1.1, 0.9), &[], 0.2, 0.01);
    let c = Centerline::new(vec![side, main]).unwrap();
    assert_eq!(c.branches[0].id, 0, "the root first");
    let lesions = grade(&c, &GradingOptions::default());
    assert_eq!(lesions.len(), 2, "{lesions:?}");
    for l in &lesions {
        eprintln!(
            "noisy: {:.2} % DS, {:.2} mm at {:.1} mm",
            100.0 * l.ds,
            l.length() / MM_M,
            l.s_mld / MM_M
        );
    }
    assert!(lesions.iter().all(|l| l.branch == 0));
    assert!((lesions[0].ds - 0.7).abs() < 0.02, "{:?}", lesions[0]);
    assert!((lesions[1].ds - 0.3).abs() < 0.02, "{:?}", lesions[1]);
    assert!(lesions[0].s_mld < lesions[1].s_mld);
}

const CSV: &str = "\
# a two-branch tree, mm
branch,parent,s,x,y,z,r
0,,0,0,0,0,2.0
0,,10,0,0,10,1.9
0,,20,0,0,20,1.8
1,0,0,0,0,20,1.2
1,0,10,7,0,27,1.1
";

/// The CSV form in millimetres arrives in metres, root first.
#[test]
fn the_csv_centerline_reads_in_metres() {
    let c = parse_csv(CSV).unwrap();
    assert_eq!(c.branches.len(), 2);
    assert_eq!(c.branches[1].parent, Some(0));
    let p = c.branches[1].samples[1];
    assert!((p.r - 1.1e-3).abs() < 1e-15 && (p.x[0] - 7e-3).abs() < 1e-15);
    assert!((c.branches[0].length() - 0.02).abs() < 1e-15);
    assert_eq!(c.children(0).count(), 1);
}

/// One error per bad file, each naming the line or the branch.
#[test]
fn bad_centerlines_name_what_is_wrong() {
    let err = |t: &str| parse_csv(t).unwrap_err();
    // a branch without radius (an empty cell)
    let e = err(&CSV.replace("1,0,10,7,0,27,1.1", "1,0,10,7,0,27,"));
    assert_eq!(e.to_string(), "line 7: column `r` is not a number: ``");
    // a negative radius
    let e = err(&CSV.replace("0,,10,0,0,10,1.9", "0,,10,0,0,10,-1.9"));
    assert_eq!(e.to_string(), "line 4: radius `r` must be > 0, is -1.9 mm");
    // a missing column
    let e = err(&CSV.replace("branch,parent,s,x,y,z,r", "branch,parent,s,x,y,z"));
    assert!(matches!(e, CenterlineError::Line { line: 2, .. }), "{e}");
    assert!(e.to_string().contains("no column `r`"), "{e}");
    // a row of the wrong length
    let e = err(&CSV.replace("0,,20,0,0,20,1.8", "0,,20,0,0,20"));
    assert_eq!(e.to_string(), "line 5: expected 7 cells, found 6");
    // a disconnected tree: a parent that is not there
    let e = err(&CSV.replace("1,0,", "1,5,"));
    assert_eq!(e.to_string(), "branch 1: parent 5 is not in the centerline");
    // two roots
    let e = err(&CSV.replace("1,0,", "1,,"));
    assert!(e.to_string().contains("one root branch"), "{e}");
    // a cycle beside the root
    let cyc = format!("{CSV}2,3,0,0,0,0,1\n2,3,1,0,0,1,1\n3,2,0,0,0,0,1\n3,2,1,0,0,1,1\n");
    let e = err(&cyc);
    assert!(e.to_string().contains("not connected to the root"), "{e}");
    // arc length that does not increase
    let e = err(&CSV.replace("0,,20,0,0,20,1.8", "0,,5,0,0,20,1.8"));
    assert!(e.to_string().contains("arc length must increase"), "{e}");
    // one parent on one row, another on the next
    let e = err(&CSV.replace("1,0,10,", "1,,10,"));
    assert!(matches!(e, CenterlineError::Line { line: 7, .. }), "{e}");
}
