// A planted history comment for Layering.APlantedNoHistoryCommentsViolation.
int answer() {
  return 42;
}  // fixed in issue 12
