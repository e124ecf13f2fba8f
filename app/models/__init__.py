"""ORM models; importing this package registers every table on ``Base.metadata``."""

from app.models.campaign import Campaign
from app.models.cruise import Cruise
from app.models.field import Field
from app.models.job import Job
from app.models.mission import Mission, MissionSample
from app.models.plan import Plan
from app.models.reading import Reading
from app.models.schedule import IrrigationSchedule
from app.models.season import Season
from app.models.weather import HandWater, WeatherDay

__all__ = [
    "Campaign",
    "Cruise",
    "Field",
    "HandWater",
    "IrrigationSchedule",
    "Job",
    "Mission",
    "MissionSample",
    "Plan",
    "Reading",
    "Season",
    "WeatherDay",
]
