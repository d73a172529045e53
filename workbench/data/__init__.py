"""Where signals come from: the built-in simulator, OpenFAST files, the sensor model, the DLC matrix."""
