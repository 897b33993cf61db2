// Golden trace hashes of physics version 2 (DefaultSettings(2)); a failing
// EvaluateTest.GoldenTraceHashesOfPhysicsVersion2 prints a new table.
// {species, seed, trace hash, displacement (hex float, exact)}
    {"walker2d", 0, 0xe28dccdde43aeb01ULL, 0x1.adb78a59793edp-7},
    {"walker2d", 1, 0xbd47dc59b8febe27ULL, 0x1.a147cdce0bb43p-2},
    {"walker2d", 2, 0x89e84bea74d303e3ULL, 0x1.20089b328f29fp-3},
    {"morph2d", 0, 0x30fab305e497a918ULL, 0x1.23d252158c251p-1},
    {"morph2d", 1, 0x206da921783f788dULL, 0x1.18192a151b0a7p+1},
    {"morph2d", 2, 0x94672ec99a3db7a8ULL, 0x1.47c0b5c75456bp+1},
    {"morph3d", 0, 0x7e547495bb47cbfeULL, -0x1.499b493e9f3bcp-4},
    {"morph3d", 1, 0x4ec9cc7d68c5f576ULL, -0x1.fd0b341bd592ep-2},
    {"morph3d", 2, 0x10f646cd247ad8beULL, -0x1.4e2c6c0b3ba0cp-2},
    {"vertebrate2d", 0, 0xd18fbd4ef4fcbd7dULL, -0x1.263be91ced63dp-3},
    {"vertebrate2d", 1, 0xf08bb19cdfab58cbULL, -0x1.e7f09e9178421p-4},
    {"vertebrate2d", 2, 0xaff9f302a37fc378ULL, -0x1.6008f3f8a1e09p-5},
    {"vertebrate3d", 0, 0xdccbe0bec94b731cULL, -0x1.925605dcfc0cbp-1},
    {"vertebrate3d", 1, 0xc8234eaf686db61cULL, 0x1.0f51a3da47577p-1},
    {"vertebrate3d", 2, 0x631797ff9cc2e9dfULL, -0x1.a10efbde5fa07p-2},
