"""The lab's harness: the real parts that tests and benchmarks both start and drive, in one
importable place: a private redis-server, fresh Postgres databases, queue workers and the
whole system (`hne up`), Debian's Chromium through Playwright, and the seeded fault schedules
of the chaos tests. Nothing here is imported by the product (backend/, worker/)."""
