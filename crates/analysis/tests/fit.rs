//! Envelope fits on Mogi's Dunham dolomite true-triaxial data (52 tests).

use saxum_analysis::fit::{fit_all, read_csv};

#[test]
fn fit_dunham_dolomite() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/dunham-dolomite-true-triaxial.csv");
    let data = read_csv(&path).unwrap();
    assert_eq!(data.len(), 52);
    let r = fit_all(&data);
    let (nu, hb, lu, mc) = (
        r.nonlinear_unified,
        r.hoek_brown,
        r.linear_unified,
        r.mohr_coulomb,
    );
    println!(
        "nonlinear unified: b = {:.2}, sigma_c = {:.1} MPa, m = {:.2}, RMS = {:.1} MPa",
        nu.b, nu.sigma_c, nu.m, nu.rms
    );
    println!(
        "Hoek-Brown (b=0):  sigma_c = {:.1} MPa, m = {:.2}, RMS = {:.1} MPa",
        hb.sigma_c, hb.m, hb.rms
    );
    println!(
        "linear unified:    b = {:.2}, sigma_c = {:.1} MPa, phi = {:.1} deg, RMS = {:.1} MPa",
        lu.b, lu.sigma_c, lu.friction_deg, lu.rms
    );
    println!(
        "Mohr-Coulomb:      sigma_c = {:.1} MPa, phi = {:.1} deg, RMS = {:.1} MPa",
        mc.sigma_c, mc.friction_deg, mc.rms
    );
    assert!(nu.rms <= hb.rms + 1e-9 && lu.rms <= mc.rms + 1e-9);
    assert!(nu.b > 0.0, "σ2 matters for Dunham dolomite");
    assert!(nu.rms < 0.6 * hb.rms);
}
