"""The localization service: detected and tracked boxes to WGS84/UTM fixes with error, speed and heading."""
