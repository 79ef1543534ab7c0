// a script with a syntax error on line 3
fn tick(p) {
    let x = ;
    #{}
}
