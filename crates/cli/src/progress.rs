//! Progress bars on stderr for work that can take more than a second or two.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar of `len` steps drawn with `template` (indicatif's syntax). Hidden with `--quiet`;
/// indicatif itself draws nothing when stderr is not a terminal, so logs and pipes stay clean.
pub fn bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        Some(len),
        if crate::quiet() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("the templates are fixed strings, checked by the tests")
            .progress_chars("=> "),
    );
    bar
}

/// A spinner with the elapsed time and `message`, ticking on its own thread, for work that
/// reports no progress of its own (a planner's search). Hidden like [`bar`].
pub fn spinner(message: String) -> ProgressBar {
    let spinner = ProgressBar::with_draw_target(
        None,
        if crate::quiet() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    spinner.set_style(
        ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}")
            .expect("a fixed template, checked by the tests"),
    );
    spinner.set_message(message);
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    spinner
}
