// Golden trace hashes; a failing EvaluateTest.GoldenTraceHashes prints a new table.
// {species, seed, trace hash, displacement (hex float, exact)}
    {"walker2d", 0, 0xfbba53eb8e9f2130ULL, -0x1.062aba481d08bp+0},
    {"walker2d", 1, 0x736db07938919eb9ULL, 0x1.f228adfa4c34p+0},
    {"walker2d", 2, 0x067142f3c01782d8ULL, 0x1.8bd5467ecfcc3p-3},
    {"morph2d", 0, 0x34c4cd4279bb45d7ULL, -0x1.dd568057b95cp-2},
    {"morph2d", 1, 0x796d90d4606df9d0ULL, 0x1.a64ebdac09302p+2},
    {"morph2d", 2, 0x517f42351388f611ULL, 0x1.73baf8502f42ep+1},
    {"morph3d", 0, 0x3535f34b96704959ULL, -0x1.ae3986a5ad20fp-4},
    {"morph3d", 1, 0x4142960696e21d84ULL, -0x1.13e8ac0e2e68dp+0},
    {"morph3d", 2, 0xec2d086dd3a36780ULL, 0x1.57cc888641b5dp+2},
