"""From model outputs to lane graphs: score and topology conversion, junction connectors, border snap."""
