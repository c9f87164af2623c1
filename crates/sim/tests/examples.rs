//! The workspace examples, run as tests so they cannot rot.

#[path = "../examples/custom_follower.rs"]
#[allow(dead_code, reason = "the example's main is for `cargo run --example`")]
mod custom_follower;

/// A user plant, a user attack and a user mask: the proposed protocol
/// contains the network, the standard one does not.
#[test]
fn custom_follower_contained_by_proposed_only() {
    let (proposed, standard) = custom_follower::check().expect("the example runs");
    assert!(
        proposed < 1.0,
        "proposed max dist over [15, 20] s = {proposed}"
    );
    assert!(
        standard > 10.0 * proposed.max(0.05),
        "standard {standard} vs proposed {proposed}"
    );
}
