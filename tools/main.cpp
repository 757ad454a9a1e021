// skelblend CLI entry point (placeholder until tools/cli.cpp lands).
int main() { return 0; }
