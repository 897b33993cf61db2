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
    {"vertebrate2d", 0, 0xd7a0d924c534c37bULL, 0x1.018553b415927p-1},
    {"vertebrate2d", 1, 0x6145a8d6f2187ba9ULL, 0x1.222d5a1e37f2fp-3},
    {"vertebrate2d", 2, 0x05f456f60ac5d3a5ULL, 0x1.11a8b5895469bp-1},
    {"vertebrate3d", 0, 0x3e0d5091c8f2aebcULL, 0x1.18da08ba9b4a3p-2},
    {"vertebrate3d", 1, 0x238b6e53da7442acULL, 0x1.c303c1faf61f1p-1},
    {"vertebrate3d", 2, 0x798829ee913de8fcULL, -0x1.303e9388f6989p-1},
