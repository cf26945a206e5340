// The shared checks point into the .rhai file.
let steps = [navigate(#{ too: "or_1" }), retry(0, pick())];
mission("checked", sequence(steps))
