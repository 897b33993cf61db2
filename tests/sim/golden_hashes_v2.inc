// Golden trace hashes of physics version 2 (DefaultSettings(2)); a failing
// EvaluateTest.GoldenTraceHashesOfPhysicsVersion2 prints a new table.
// {species, seed, trace hash, displacement (hex float, exact)}
    {"walker2d", 0, 0x3755a7e5a6248ad5ULL, 0x1.22648021c79f6p-5},
    {"walker2d", 1, 0x19678415483db5edULL, 0x1.1b380f8ffbfc5p-1},
    {"walker2d", 2, 0xda6266e7c0dfd59eULL, 0x1.3a1d7fdd848edp-3},
    {"morph2d", 0, 0x016c94b2150d8bf5ULL, 0x1.8edcc14103dbdp-2},
    {"morph2d", 1, 0x8f0740d881e5672eULL, 0x1.468bf92183195p+0},
    {"morph2d", 2, 0x494857dcac379cb0ULL, 0x1.42226d49a7b5bp+1},
    {"morph3d", 0, 0x5045255ad2c3cd88ULL, -0x1.b32809471d7dp-4},
    {"morph3d", 1, 0xaf511afe569dc2ecULL, -0x1.e576f5ce044e7p-3},
    {"morph3d", 2, 0x9a81fc25db04c90aULL, -0x1.2557096b90f6ap-3},
