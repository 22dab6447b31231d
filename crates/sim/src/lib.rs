pub type Real = f64;
