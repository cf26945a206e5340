let n = 0;
loop { n += 1; }
mission("never", sequence([dock()]))
